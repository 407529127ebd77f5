"""What a sweep will cost before it starts: its plan (units needed now, how many are stored) and a
time estimate from the expected cost of each unit.

A unit's expected cost is its fluid solves (``N x periods`` physical steps, times the scheme's fluid
solves a step, times the whole runs a flutter search still takes) times the seconds a fluid solve
takes at that N: an implicit Adams scheme's step (two solves) costs twice an explicit one's.

* Seconds a solve come, in this order, from the stored records of the same case, flow solver and
  settings (each search's runs and each non-search unit: wall time over fluid solves, measured on
  this store's machine), at the stored N nearest the unit's (interpolated in log N between the
  nearest below and above: a finer step needs fewer pseudo-iterations a solve, 48 at N = 100
  against 63 at 25 on the AGARD wing), else from the flow solver's own ``step_seconds()`` (a
  figure measured on the solver's development machine, said so), else are unknown.
* Runs a search takes: the median of the stored searches that found a root (a search where every
  run diverged costs a fraction of whole runs and says nothing of the rest) and started about as far
  from it as this one starts from its expected root (the same scheme's stored root at the nearest N:
  a relative distance within a factor of ``SEED_FACTOR``, distances below ``SEED_FLOOR`` counted as
  it; on the AGARD wing a start 3e-5 from the root took 2 runs, 1.5e-3 to 5e-3 took 4, 0.15 took 7),
  else of all of them, else ``RUNS_PER_SEARCH``.  A search the plan seeds (``seed = "coarser"``) starts
  at the seed rule's prediction of its root, so its distance is how far that rule has missed the
  plan's stored roots (:func:`seed_error`: on the AGARD wing a median 1.6e-4, where CA-R-K's seed at
  N = 100 lay 7.5 % from its N = 50 root and 0.1 % from its own), where any pair is stored.  Less the
  whole-run equivalents (fluid solves over a
  whole run's) of the runs the unit's own search has stored already (it resumes from them) and of the
  run it has saved part way in this machine's cache (:func:`benchsuite.resume.saved_progress`: it goes on
  from there), at least one.

The stability scans plan their N as verdicts come in, so the plan counts the units needed now and
says that more follow.
"""

from __future__ import annotations

import json
import math
import os
import statistics
from dataclasses import dataclass, field

from benchsuite.executors import worker_threads
from benchsuite.flutter import root_status
from benchsuite.store import CorruptResult, Record, ResultsStore, search_key
from benchsuite.sweep.planner import Planner, kept_searches

#: Runs a flutter search takes, where the store has none of its own to tell (the paper-N sweeps on
#: theodorsen: 3-6 runs a search, a median of 4).
RUNS_PER_SEARCH = 4.0
#: Stored searches count as alike when their starts' relative distances from their roots are within
#: this factor of each other ...
SEED_FACTOR = 3.0
#: ... distances below this one (the searches' usual tolerance) being no different from it.
SEED_FLOOR = 1e-4


@dataclass
class SweepPlan:
    """The units a sweep needs now and their estimated cost."""

    needed: list = field(default_factory=list)      # unit configurations to compute now
    later: list = field(default_factory=list)       # flutter searches after their coarser N's (seeded from them)
    stored: int = 0                                 # units of the plan already in the store
    seconds: float | None = None                    # estimated wall time of the needed units, one worker
    basis: str = ""                                 # where the seconds a step come from
    adaptive: bool = False                          # stability scans add units as verdicts come in
    elsewhere: int = 0                              # needed units another sweep on this store computes now
    per_unit: dict = field(default_factory=dict)    # a needed unit's key -> its estimated seconds (or None)
    threads: int = 1                                # the flow solver's threads a worker, as planned
    seed_error: float | None = None                 # the seed rule's median miss so far (seed = coarser)
    seed_alike: bool = False                        # whether stored searches started about as near their roots

    def text(self, workers: int = 1) -> str:
        kinds = {}
        for cfg in self.needed:
            kinds[cfg["kind"]] = kinds.get(cfg["kind"], 0) + 1
        what = ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())) or "nothing"
        est = ("time unknown (no stored units of this solver, and it gives no step cost)" if self.seconds is None
               else f"about {_duration(self.seconds / max(workers, 1))} on {workers} worker(s) ({self.basis})")
        more = ("; the stability scans add units as their verdicts come in (each planned as a whole run: one that "
                "diverges stops early, so for those the time is an upper bound)") if self.adaptive else ""
        other = (f"; {self.elsewhere} of them another sweep on this store is computing now (left to it)"
                 if self.elsewhere else "")
        how = ("as if from the plan's start" if self.seed_error is None else
               f"as searches that start {self.seed_error:.1e} from their roots, the seed rule's median miss so far"
               + ("" if self.seed_alike else ", at the median runs of all stored searches: none started as near"))
        after = (f", then {len(self.later)} flutter searches seeded from their roots (counted in the time "
                 f"{how})" if self.later else "")
        return (f"plan: {len(self.needed)} units to compute now ({what}){after}, {self.stored} stored and reused; "
                f"{est}{more}{other}")


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 2 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


def _solves_per_step(scheme: str, registry) -> float:
    """A scheme's fluid solves a step (1 where it does not say: a strong scheme's sub-iterations vary)."""
    from benchsuite.errors import BenchsuiteError

    try:
        return float(registry.scheme(scheme).fluid_solves_per_step or 1)
    except BenchsuiteError:
        return 1.0


def _whole_run_solves(cfg: dict, registry) -> float:
    """The fluid solves of one whole run of a unit (``N x periods`` steps)."""
    return cfg["n_per_period"] * cfg["periods"] * _solves_per_step(cfg["scheme"], registry)


#: The work an added thread does, against the first, where a sweep's threads differ from every stored
#: run's: an assumption (the 3D five-stage iteration runs 1.78x faster on two threads than on one,
#: quiet machine, ``tests/benchmarks/test_euler3d_bench.py``).
THREAD_GAIN = 0.8


def _speedup(threads: int) -> float:
    return 1.0 + THREAD_GAIN * (max(1, threads) - 1)


def run_threads(run: dict) -> int:
    """The threads a stored run ran its flow solver on: its ``threads``, else (a run stored before they
    were kept) its CPU time over its wall time, rounded, at least 1."""
    t = run.get("threads")
    if t:
        return int(t)
    cpu, wall = run.get("cpu_time_s"), run.get("wall_time_s")
    return max(1, round(cpu / wall)) if cpu and wall else 1


@dataclass
class StoredCosts:
    """What a store's records of one case, solver and settings say a sweep's units cost."""

    per_solve: dict = field(default_factory=dict)    # threads -> {N -> seconds a fluid solve (medians)}
    runs_per_search: float = RUNS_PER_SEARCH         # whole runs a search that finds a root takes
    done: dict = field(default_factory=dict)         # a search's key -> fluid solves of its stored runs
    searches: list = field(default_factory=list)     # (its start's relative distance from its root, runs)
    roots: dict = field(default_factory=dict)        # (scheme, N) -> a stored search's root
    seed_error: float | None = None                  # the seed rule's median error on the stored roots

    def expected_runs(self, cfg: dict, seeded: bool = False) -> float:
        """The whole runs the search ``cfg`` is expected to take (module notes); ``seeded``: it starts
        where the plan's seed rule puts it (``seed = "coarser"``), as far from its root as the rule
        has missed the stored roots (:attr:`seed_error`, where known)."""
        if not self.searches:
            return self.runs_per_search
        if seeded and self.seed_error is not None:
            return self._alike(self.seed_error)
        ns = [m for (sch, m) in self.roots if sch == cfg["scheme"] and m != cfg["n_per_period"]]
        start = cfg.get("vstar_guess")
        if not ns or start is None:
            return self.runs_per_search
        near = min(ns, key=lambda m: (abs(math.log(m / cfg["n_per_period"])), m))
        return self._alike(seed_distance(start, self.roots[(cfg["scheme"], near)]))

    def alike(self, d: float) -> list[int]:
        """The runs of the stored searches that started about ``d`` from their roots."""
        return [runs for dd, runs in self.searches if abs(math.log(dd / d)) <= math.log(SEED_FACTOR)]

    def _alike(self, d: float) -> float:
        """Their median, else that of all the stored searches."""
        alike = self.alike(d)
        return float(statistics.median(alike)) if alike else self.runs_per_search

    def basis_threads(self, threads: int) -> int | None:
        """The stored runs' thread count an estimate for ``threads`` uses: the same where stored, else
        the nearest (fewer first); ``None`` where nothing is stored."""
        if not self.per_solve:
            return None
        return min(self.per_solve, key=lambda t: (abs(t - threads), t))

    def seconds_a_solve(self, n: float, threads: int = 1) -> float | None:
        """At ``n`` steps a period, on ``threads``.  The stored runs on as many threads at that N; else
        the best-covered thread count's figures (interpolated in log N between the nearest stored N
        below and above, the nearest outside their range: a finer step takes fewer pseudo-iterations a
        solve), times the median ratio of the two counts' figures at the N both have; where they share
        none, the runs on as many threads alone; where none ran on as many, the nearest count's scaled
        by :data:`THREAD_GAIN` (an assumption)."""
        basis = self.basis_threads(threads)
        if basis is None:
            return None
        own = self.per_solve[basis]
        if basis == threads and n in own:
            return own[n]
        ref = max(sorted(self.per_solve), key=lambda t: len(self.per_solve[t]))
        common = sorted(set(own) & set(self.per_solve[ref]))
        if common:
            ratio = statistics.median(own[m] / self.per_solve[ref][m] for m in common)
            sec = _interpolated(self.per_solve[ref], n) * ratio
        else:
            sec = _interpolated(own, n)
        return sec * _speedup(basis) / _speedup(threads)


def _interpolated(by_n: dict, n: float) -> float:
    """``by_n`` (N -> seconds) at ``n``: interpolated in log N between the nearest N below and above,
    the nearest one's figure outside their range."""
    ns = sorted(by_n)
    below, above = [m for m in ns if m <= n], [m for m in ns if m >= n]
    if not below or not above:
        return by_n[ns[0] if not below else ns[-1]]
    a, b = below[-1], above[0]
    if a == b:
        return by_n[a]
    w = math.log(n / a) / math.log(b / a)
    return (1.0 - w) * by_n[a] + w * by_n[b]


def seed_distance(start: float, root: float) -> float:
    """How far a search starts from its root, relative to it, at least :data:`SEED_FLOOR`."""
    return max(abs(float(start) - float(root)) / abs(float(root)), SEED_FLOOR)


def stored_costs(store: ResultsStore, case: str, solver: str, settings: dict,
                 progress: list[dict] | None = None) -> StoredCosts:
    """:class:`StoredCosts` from the stored records of one case and solver with the same settings, and
    from ``progress`` (:func:`~benchsuite.resume.saved_progress`: the runs saved part way in the cache,
    their fluid solves so far counted as their searches' done work)."""
    by_n: dict[tuple[int, int], list[float]] = {}
    by_unit: dict[tuple[int, int], list[float]] = {}
    runs: list[int] = []
    out = StoredCosts()
    folder = store.directory(case, solver)
    for path in sorted(folder.glob("*/*.json")) if folder.is_dir() else []:
        try:
            doc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        cfg, res = doc.get("config", {}), doc.get("result", {})
        if cfg.get("solver", {}).get("settings") != settings or res.get("status") == "failed":
            continue
        kind = cfg.get("kind")
        t = res.get("wall_time_s" if kind == "flutter-run" else "unit_wall_time_s")
        if kind == "flutter":
            root = res.get("flutter_speed_index")
            if root is not None:
                runs.append(len(res.get("runs", [])))
                if "scheme" in cfg and "n_per_period" in cfg:
                    out.roots[(cfg["scheme"], int(cfg["n_per_period"]))] = float(root)
                if cfg.get("vstar_guess") is not None:
                    out.searches.append((seed_distance(cfg["vstar_guess"], root), len(res.get("runs", []))))
            solves = sum(r.get("fluid_solves", 0) for r in res.get("runs", []))
            threads = max((run_threads(r) for r in res.get("runs", [])), default=1)
        else:
            solves = res.get("fluid_solves", 0)
            threads = run_threads(res)
        if kind == "flutter-run" and solves:
            key = search_key(cfg)
            out.done[key] = out.done.get(key, 0.0) + float(solves)
        if t and solves and "n_per_period" in cfg:
            # a search's own runs where they are stored (a worker without the store's disk keeps none)
            into = by_unit if kind == "flutter" else by_n
            into.setdefault((threads, int(cfg["n_per_period"])), []).append(float(t) / float(solves))
    for doc in progress or []:
        about = doc["about"]
        if (about.get("kind") == "flutter-run" and about.get("case", {}).get("name") == case
                and about.get("solver", {}).get("name") == solver and about["solver"].get("settings") == settings):
            key = search_key(about)
            out.done[key] = out.done.get(key, 0.0) + float(doc.get("fluid_solves", 0.0))
    for (threads, n), v in {**by_unit, **by_n}.items():
        out.per_solve.setdefault(threads, {})[n] = statistics.median(v)
    if runs:
        out.runs_per_search = float(statistics.median(runs))
    return out


def seed_error(planner: Planner, an) -> float | None:
    """How far the seed rule (:meth:`Planner.seed`) has missed on the plan's stored searches: the median
    relative distance, over each scheme's consecutive N whose searches both found the flutter root
    (the roots a seed is taken from), of the seed from the coarser root to the finer one (``None``:
    no such pair)."""
    ns = planner.plan["n_per_period"]

    def root(scheme: str, n: int) -> float | None:
        rec = an.flutter.get((scheme, n), (None, None))[1]
        ok = isinstance(rec, Record) and root_status(rec.result, planner.omega_ref) == "ok"
        return float(rec.result["flutter_speed_index"]) if ok else None

    errs = []
    for s in planner.plan["schemes"]:
        for nc, n in zip(ns, ns[1:]):
            rc, rf = root(s, nc), root(s, n)
            if rc is not None and rf is not None:
                errs.append(seed_distance(planner.seed(s, (nc, rc), n), rf))
    return float(statistics.median(errs)) if errs else None


def _unit_seconds(cfg: dict, costs: StoredCosts, per_solve: float | None, registry, threads: int = 1,
                  seeded: bool = False) -> float | None:
    """A unit's expected seconds on ``threads`` (``per_solve``: the solver's own figure, where the store
    has none; ``seeded``: a search that starts at the seed rule's start)."""
    sec = costs.seconds_a_solve(cfg["n_per_period"], threads) or per_solve
    if sec is None:
        return None
    whole = _whole_run_solves(cfg, registry)
    if cfg["kind"] != "flutter":
        return whole * sec
    left = max(costs.expected_runs(cfg, seeded) - costs.done.get(search_key(cfg), 0.0) / whole, 1.0)
    return left * whole * sec


def plan_sweep(plan: dict, store: ResultsStore, registry=None, force: bool = False,
               workers: int | None = None) -> SweepPlan:
    """The units a sweep of ``plan`` needs now (nothing is computed) and their estimated cost, for
    ``workers`` local workers (each giving its flow solver its share of the cores; ``None``: threads
    as the flow solver takes them in this process)."""
    from benchsuite.plugins import default_registry

    registry = registry or default_registry()
    planner = Planner(plan, registry)
    out = SweepPlan()

    stored: set[str] = set()

    def lookup(cfg: dict):
        if force:
            return None
        try:
            rec = store.load(cfg)
        except CorruptResult:                # the sweep will warn and recompute it: it is needed
            return None
        if rec is None or rec.status == "failed":
            return None                      # a failed unit is recomputed by the sweep: one to compute
        stored.add(planner.key_of(cfg))      # each unit once, however often the analysis asks
        return rec

    an = planner.analyse(lookup, kept_searches(store, plan))
    out.stored = len(stored)
    out.needed = list(an.needed)
    out.later = list(an.later)
    out.elsewhere = sum(store.claim_holder(c) is not None for c in out.needed)
    out.adaptive = "stability" in plan["tables"] and not an.complete
    case, solver = plan["case"]["name"], plan["solver"]["name"]
    from benchsuite.resume import saved_progress

    costs = stored_costs(store, case, solver, plan["solver"]["settings"], saved_progress())
    hint = None
    solver_cls = registry.solver(solver)
    threads = int(solver_cls.planned_threads(worker_threads(workers) if workers else (os.cpu_count() or 1),
                                             plan["solver"]["settings"]))
    basis = costs.basis_threads(threads)
    out.basis = "from this store's units of the same solver and settings"
    if basis is not None and (basis != threads or len(costs.per_solve) > 1):
        out.basis += (f", on {threads} thread(s) a worker" if basis == threads else
                      f", run on {basis} thread(s), scaled to {threads} a worker by an assumed "
                      f"{THREAD_GAIN:g} of a thread's work for each added thread, an assumption that may be "
                      "wrong either way")
    if not costs.per_solve:
        flow = solver_cls(**plan["solver"]["settings"])
        hint = getattr(flow, "step_seconds", lambda: None)()
        if hint is not None:
            out.basis = f"from {solver}'s own step cost, measured on its development machine: an estimate"
    seeding = plan.get("seed") == "coarser"
    if seeding:
        costs.seed_error = out.seed_error = seed_error(planner, an)
        out.seed_alike = out.seed_error is not None and bool(costs.alike(out.seed_error))
    # (its name in the plan, config, seeded): a search held for later is seeded, a needed one where it
    # does not start at the plan's start (a kept one does)
    units = ([(planner.key_of(c), c, seeding and c["kind"] == "flutter" and c.get("vstar_guess") != planner.vstar0)
              for c in out.needed] + [(later_key(c), c, seeding) for c in out.later])
    each = [_unit_seconds(c, costs, hint, registry, threads, seeded) for _, c, seeded in units]
    out.per_unit = {name: t for (name, _, _), t in zip(units, each)}
    out.threads = threads
    if all(t is not None and math.isfinite(t) for t in each):
        out.seconds = float(sum(each))
    return out


def later_key(cfg: dict) -> str:
    """The plan's name for a flutter search it holds for later (:attr:`SweepPlan.later`): its start,
    and so its key, is known only once the coarser N's roots are."""
    return f"later:{cfg['scheme']}:{int(cfg['n_per_period'])}"


def eta_seconds(elapsed: float, work_done: float, work_total: float) -> float | None:
    """The time left: elapsed times the work left over the work done (``None`` before any is done)."""
    if work_done <= 0 or work_total <= work_done:
        return None if work_done <= 0 else 0.0
    return elapsed * (work_total - work_done) / work_done


__all__ = ["SEED_FACTOR", "SEED_FLOOR", "THREAD_GAIN", "StoredCosts", "SweepPlan", "eta_seconds", "later_key", "plan_sweep", "run_threads", "seed_distance", "seed_error", "stored_costs"]
