"""The sweep itself: a scheduling loop that runs (or reuses) the units a plan needs on an executor.

:func:`run_sweep` asks the :class:`~benchsuite.sweep.planner.Planner` for the units needed, submits
them cheapest-last, stores each as it finishes, survives failing runs and dying workers, and
returns a :class:`SweepOutcome`; :func:`write_manifest` records the sweep (``sweep.json``) that a
report replays.
"""

from __future__ import annotations

import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import heapq
import itertools
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from benchsuite.api import BenchsuiteError
from benchsuite.executors import limit_blas_threads, make_executor
from benchsuite.resume import forget
from benchsuite.store import CorruptResult, ResultsStore, provenance
from benchsuite.sweep.planner import Analysis, Planner, kept_searches
from benchsuite.sweep.units import execute_unit, outcome_text, unit_label


@dataclass
class SweepOutcome:
    plan: dict
    analysis: Analysis
    known: dict                      # key -> Record | FAILED
    failures: dict                   # key -> (config, error)
    reused: int = 0
    computed: int = 0
    computed_keys: list = field(default_factory=list)   # the units this sweep computed, in order
    corrupt: list = field(default_factory=list)
    wall_time_s: float = 0.0
    executor: str = ""

    @property
    def total(self) -> int:
        return self.reused + self.computed + len(self.failures)


class _Progress:
    """Rich progress on stderr: units done, reused, failed, and an ETA over the units computed.

    Where stderr is not a terminal (a log file, CI, ``nohup``), one plain line per finished unit
    instead, so that a sweep of hours shows where it is."""

    def __init__(self, enabled: bool, title: str) -> None:
        self.bar = None
        self.lines = False
        self.t0 = time.perf_counter()
        self.eta = "-"
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            con = Console(stderr=True)
            if not con.is_terminal:
                self.lines = True
                return
            self.bar = Progress(TextColumn("{task.description}"), BarColumn(bar_width=24),
                                TextColumn("{task.fields[done]}/{task.fields[known]} done · {task.fields[reused]} reused · "
                                           "{task.fields[failed]} failed"),
                                TimeElapsedColumn(), TextColumn("ETA {task.fields[eta]}"), console=con, transient=True)
            self.bar.start()
            self.task = self.bar.add_task(title, total=1, done=0, known=0, reused=0, failed=0, eta="-")

    def update(self, *, done: int, known: int, reused: int, failed: int, work_done: float, work_total: float) -> None:
        """The ETA is the elapsed time times the work left over the work computed so far (reused units
        are neither: they cost nothing), worked out afresh at each update, so it never freezes."""
        from benchsuite.sweep.estimate import _duration, eta_seconds

        left = eta_seconds(time.perf_counter() - self.t0, work_done, work_total)
        self.eta = "-" if left is None else _duration(left)
        if self.bar is not None:
            self.bar.update(self.task, completed=work_done, total=max(work_total, 1e-9), done=done, known=known,
                            reused=reused, failed=failed, eta=self.eta)

    def unit(self, text: str) -> None:
        """A finished unit's line (where there is no bar)."""
        if self.lines:
            print(f"{time.strftime('%H:%M:%S')} {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _pause(seconds: float) -> None:
    """The wait between two looks at units another sweep holds."""
    time.sleep(seconds)


def _unit_cost(config: dict, registry) -> float:
    """A rough cost estimate (steps times fluid solves a step; a search takes about four runs)."""
    try:
        fs = registry.scheme(config["scheme"]).fluid_solves_per_step or 1
    except BenchsuiteError:
        fs = 1
    steps = config["n_per_period"] * config["periods"]
    return steps * (1.0 + 0.3 * (fs - 1)) * (4.0 if config["kind"] == "flutter" else 1.0)


def _priority(kind: str, depth: int | None, cost: float) -> tuple:
    """The order units start in (smallest first): stability runs first; of those, a scan's next N
    (``depth``: the verdicts its scan has so far; ``None``: not a scan's step) before the runs that fix
    the converged reference, since a scan is a chain of runs one after another and its steps are the
    sweep's critical path (and a sweep stopped part way has the paper's stability limits first).  The
    scans' steps go breadth first, the fewest verdicts first and then the cheapest, so that every
    scheme's chain advances together (a piece stopped part way has each scheme's bound so far, not
    one scheme's limit); independent units costliest first, so that workers finish together."""
    if depth is None:
        return (0 if kind == "stability" else 1, 1, 0, -cost)
    return (0 if kind == "stability" else 1, 0, depth, cost)


def run_sweep(plan: dict, store: ResultsStore, executor: cf.Executor | None = None, *, force: bool = False,
              registry=None, progress: bool = False, warn: Callable[[str], None] | None = None,
              poll_s: float = 10.0, compute: bool = True) -> SweepOutcome:
    """Run (or reuse) every unit a plan needs; store each as it finishes.

    Units already stored are reused (unless ``force``); a corrupt record is reported through ``warn``
    and recomputed.  A unit that raises, or whose worker dies, is recorded as failed (its record
    holds the error) and the sweep goes on.  Interrupting (``KeyboardInterrupt``) keeps what is
    stored; a later call resumes from it.

    Each unit is claimed in the store before it is computed (:meth:`ResultsStore.claim`), so the same
    sweep started in several processes on one store splits its units between them: a unit another
    sweep holds is left to it, and once nothing else is left this one waits (polling every
    ``poll_s`` seconds) for those units, takes the ones whose holder died, and goes on with what
    their results make needed (the stability scans' next N).

    ``compute=False`` computes nothing: the outcome is the analysis of what is stored (the units
    still needed are its ``analysis.needed``), and the manifest is not touched.
    """
    from benchsuite.plugins import default_registry

    registry = registry or default_registry()
    warn = warn or (lambda msg: print(f"warning: {msg}", file=sys.stderr))
    own_executor = executor is None
    executor = executor or make_executor("serial")
    if getattr(executor, "kind", "") == "serial":
        limit_blas_threads(1)
    planner = Planner(plan, registry)
    kept = kept_searches(store, plan)        # under seed = "coarser": the searches kept from the start
    known: dict[str, Any] = {}
    failures: dict[str, tuple[dict, str]] = {}
    out = SweepOutcome(plan=plan, analysis=Analysis(plan=plan), known=known, failures=failures,
                       executor=getattr(executor, "describe", lambda: type(executor).__name__)())
    t_start = time.perf_counter()
    if compute:
        store.save_manifest(plan["case"]["name"], plan["solver"]["name"],
                            {"plan": plan, "status": "running", "provenance": provenance()})

    queue: list = []                 # (priority, seq, key)
    best: dict[str, tuple] = {}      # a queued key's current priority (entries with another are stale)
    configs: dict[str, dict] = {}
    queued: set[str] = set()
    in_flight: dict[cf.Future, str] = {}
    suspects: list[str] = []         # units in flight when a worker died: rerun one at a time
    claims: dict[str, Any] = {}      # key -> this sweep's claim of a unit it computes
    elsewhere: dict[str, dict] = {}  # key -> (config) of units another sweep holds
    breaks: dict[str, int] = {}
    seq = itertools.count()
    work = {"done": 0.0, "total": 0.0}
    bar = _Progress(progress, f"sweep {plan['case']['name']}/{plan['solver']['name']}")

    started = time.time()

    def stored(key: str, cfg: dict, *, quiet: bool = False) -> Any:
        """The unit's stored record where this sweep takes it as the unit's result (into ``known``), else
        ``None`` (to compute).  A record is taken unless ``force`` (then only one another sweep on
        this store saved since this one started); a stored failure only where another sweep saved it
        since this one started (not to be retried at once) or nothing is computed (``compute=False``)."""
        try:
            rec = store.load(cfg)
        except CorruptResult as exc:
            if not quiet:
                out.corrupt.append(str(exc))
                warn(f"{exc}; recomputing")
            return None
        if rec is None:
            return None
        try:
            fresh = rec.path.stat().st_mtime >= started
        except OSError:
            fresh = False
        if force and not fresh:
            return None
        if rec.status == "failed":
            if compute and not fresh:
                return None                  # a failure of an earlier sweep: retried
            failures[key] = (cfg, str(rec.result.get("error", "")))
        else:
            out.reused += 1
        known[key] = rec
        return rec

    def lookup(cfg: dict) -> Any:
        key = planner.key_of(cfg)
        if key in known:
            return known[key]
        if key in queued:
            return None
        return stored(key, cfg)

    def enqueue(cfg: dict, scanning: dict) -> None:
        key = planner.key_of(cfg)
        if key in known or key in elsewhere:
            return
        prio = _priority(cfg["kind"], scanning.get(key), _unit_cost(cfg, registry))
        if key in queued:
            if key in best and prio < best[key]:     # queued as a reference run, now a scan's step too
                best[key] = prio
                heapq.heappush(queue, (prio, next(seq), key))
            return
        queued.add(key)
        configs[key] = cfg
        work["total"] += _unit_cost(cfg, registry)
        best[key] = prio
        heapq.heappush(queue, (prio, next(seq), key))

    said: set[str] = set()

    def finish(key: str, payload: Any, error: str | None = None) -> None:
        cfg = configs[key]
        for msg in (payload.get("warnings", []) if isinstance(payload, dict) else []):
            if msg not in said:
                said.add(msg)
                warn(msg)
        queued.discard(key)
        work["done"] += _unit_cost(cfg, registry)
        if error is None and isinstance(payload, dict) and not payload.get("failed"):
            meta = {**provenance(), "executor": out.executor}
            known[key] = store.save(cfg, payload["result"], payload.get("arrays"), meta)
            if cfg["kind"] == "stability":   # its worker's run kept its result in the cache until now
                forget("stability", cfg)
            out.computed += 1
            out.computed_keys.append(key)
            bar.unit(f"{len(known)}/{len(known) + len(queued)} done: {unit_label(cfg)}: "
                     f"{outcome_text(payload['result'])} · ETA {bar.eta}")
        else:
            err = error or (payload.get("error") if isinstance(payload, dict) else repr(payload))
            detail = payload.get("traceback", "") if isinstance(payload, dict) else ""
            failures[key] = (cfg, err)
            known[key] = store.save(cfg, {"status": "failed", "error": err, "traceback": detail},
                                    None, {**provenance(), "executor": out.executor})
            if cfg["kind"] == "stability":   # a retry runs it again, not its failed ending
                forget("stability", cfg)
            bar.unit(f"{len(known)}/{len(known) + len(queued)} done: {unit_label(cfg)}: failed: {err}")
        if key in claims:                    # stored first: whoever claims it next finds the record
            claims.pop(key).release()

    def take(key: str) -> bool:
        """Claim a queued unit for this sweep; ``False`` where another sweep holds it or has stored it."""
        cfg = configs[key]
        claim = store.claim(cfg)
        if claim is None or stored(key, cfg, quiet=True) is not None:   # held, or stored since this sweep looked
            queued.discard(key)
            work["total"] -= _unit_cost(cfg, registry)
        if claim is None:
            elsewhere[key] = cfg
            holder = store.claim_holder(cfg) or {}
            who = f" (pid {holder['pid']} on {holder['host']})" if "pid" in holder and "host" in holder else ""
            bar.unit(f"{unit_label(cfg)}: another sweep is computing it{who}; left to it")
            return False
        if key in known:                     # finished by another sweep since this one looked
            claim.release()
            return False
        claims[key] = claim
        return True

    def look_elsewhere() -> None:
        """Units another sweep held and holds no longer: stored by it (the analysis finds them: its
        holder stores before it lets go), or not (it died: queued here)."""
        for key, cfg in list(elsewhere.items()):
            if store.claim_holder(cfg) is None:
                elsewhere.pop(key)

    def broken_pool() -> None:
        """A worker died: every unit in flight is a suspect, to be rerun alone on a fresh pool."""
        for fut, k in list(in_flight.items()):
            in_flight.pop(fut)
            breaks[k] = breaks.get(k, 0) + 1
            if breaks[k] >= 2:
                finish(k, None, "worker process died while running this unit")
            else:
                suspects.append(k)
        executor.restart()

    # local workers share this disk: their flutter searches keep each run in the store as it finishes
    runs = str(store.root.resolve()) if getattr(executor, "kind", "") in ("serial", "process") else None

    def submit(key: str) -> None:
        import functools

        if force and configs[key]["kind"] == "stability":   # recomputed: from its start, not an earlier save
            forget("stability", configs[key])

        fn = functools.partial(execute_unit, runs=runs, case_source=plan.get("case_source"), notes=bar.lines)
        if getattr(executor, "kind", "") == "serial" and registry is not default_registry():
            fn = functools.partial(execute_unit, registry=registry, runs=runs, case_source=plan.get("case_source"),
                                   notes=bar.lines)
        try:
            fut = executor.submit(fn, configs[key])
        except BrokenProcessPool:           # it broke between two submissions
            broken_pool()
            fut = executor.submit(fn, configs[key])
        in_flight[fut] = key

    def refresh() -> None:
        bar.update(done=len(known), known=len(known) + len(queued), reused=out.reused, failed=len(failures),
                   work_done=work["done"], work_total=work["total"])

    try:
        while True:
            an = planner.analyse(lookup, kept)
            out.analysis = an
            if not compute:
                break
            for cfg in an.needed:
                enqueue(cfg, an.scanning)
            refresh()
            if not queue and not in_flight and not suspects:
                if not elsewhere:
                    break
                _pause(poll_s)               # what is left, another sweep computes: wait for it
                look_elsewhere()
                continue
            capacity = 1 if suspects else max(1, int(getattr(executor, "n_workers", 1)))
            while len(in_flight) < capacity:
                if suspects:
                    if in_flight:
                        break
                    submit(suspects.pop(0))
                    break
                if not queue:
                    break
                prio, _, key = heapq.heappop(queue)
                if best.get(key) != prio:            # an entry its key's better priority replaced
                    continue
                del best[key]
                if take(key):
                    submit(key)
            if not in_flight:
                continue
            done, _ = cf.wait(list(in_flight), timeout=0.5, return_when=cf.FIRST_COMPLETED)
            broken = False
            for fut in done:
                try:
                    payload = fut.result()
                except BrokenProcessPool:
                    broken = True                       # handled below, with the rest of the pool's futures
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. dask's KilledWorker
                    finish(in_flight.pop(fut), None, f"{type(exc).__name__}: {exc}")
                    continue
                finish(in_flight.pop(fut), payload)
            if broken:
                broken_pool()
    except KeyboardInterrupt:
        for fut in in_flight:
            fut.cancel()
        raise
    finally:
        for claim in claims.values():
            claim.release()
        bar.close()
        if own_executor:
            executor.shutdown()
    out.wall_time_s = time.perf_counter() - t_start
    return out


def write_manifest(store: ResultsStore, outcome: SweepOutcome, command: str) -> Path:
    an = outcome.analysis
    plan = outcome.plan
    return store.save_manifest(plan["case"]["name"], plan["solver"]["name"], {
        "plan": plan, "status": "complete" if an.complete and not outcome.failures else "incomplete",
        "command": command, "provenance": provenance(), "executor": outcome.executor,
        "reference": an.reference, "wall_time_s": outcome.wall_time_s,
        "counts": {"total": outcome.total, "reused": outcome.reused, "computed": outcome.computed,
                   "failed": len(outcome.failures), "corrupt": len(outcome.corrupt)},
        "stability_limits": {s: {"stability_limit": ss.stability()[0] if ss.bounded_status == "done" else None,
                                 "stability_status": ss.bounded_status,
                                 "accuracy_limit": ss.accuracy()[0] if ss.status == "done" else None,
                                 "accuracy_below": ss.accuracy()[1] if ss.status == "done" else None,
                                 "status": ss.status}
                             for s, ss in an.stability.items()},
    })
