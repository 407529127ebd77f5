"""What a sweep will cost before it starts: its plan (units needed now, how many are stored) and a
time estimate from the expected cost of each unit.

A unit's expected cost is its fluid solves (``N x periods`` physical steps, times the scheme's fluid
solves a step, times the runs a flutter search takes) times the seconds a fluid solve takes: an
implicit Adams scheme's step (two solves) costs twice an explicit one's.  The seconds a solve come,
in this order, from the stored units of the same case, flow solver and settings (their wall time over
their fluid solves: measured on this store's machine), else from the flow solver's own
``step_seconds()`` (a figure measured on the solver's development machine, said so), else are
unknown.  The stability scans plan their N as verdicts come in, so the plan counts the units needed
now and says that more follow.
"""

from __future__ import annotations

import json
import math
import statistics
from dataclasses import dataclass, field

from benchsuite.store import CorruptResult, ResultsStore
from benchsuite.sweep.planner import Planner

#: Runs a flutter search takes, where the store has none of its own to tell (the paper-N sweeps on
#: theodorsen: 3-6 runs a search, a median of 4).
RUNS_PER_SEARCH = 4.0


@dataclass
class SweepPlan:
    """The units a sweep needs now and their estimated cost."""

    needed: list = field(default_factory=list)      # unit configurations to compute now
    stored: int = 0                                 # units of the plan already in the store
    seconds: float | None = None                    # estimated wall time of the needed units, one worker
    basis: str = ""                                 # where the seconds a step come from
    adaptive: bool = False                          # stability scans add units as verdicts come in

    def text(self, workers: int = 1) -> str:
        kinds = {}
        for cfg in self.needed:
            kinds[cfg["kind"]] = kinds.get(cfg["kind"], 0) + 1
        what = ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())) or "nothing"
        est = ("time unknown (no stored units of this solver, and it gives no step cost)" if self.seconds is None
               else f"about {_duration(self.seconds / max(workers, 1))} on {workers} worker(s) ({self.basis})")
        more = "; the stability scans add units as their verdicts come in" if self.adaptive else ""
        return f"plan: {len(self.needed)} units to compute now ({what}), {self.stored} stored and reused; {est}{more}"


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


def _unit_solves(cfg: dict, runs_per_search: float, registry) -> float:
    """The fluid solves a unit is expected to take."""
    steps = cfg["n_per_period"] * cfg["periods"] * _solves_per_step(cfg["scheme"], registry)
    return steps * (runs_per_search if cfg["kind"] == "flutter" else 1.0)


def stored_step_seconds(store: ResultsStore, case: str, solver: str, settings: dict) -> tuple[float | None, float]:
    """``(seconds a fluid solve, runs a search)`` from the stored units of one case and solver with the
    same settings (medians over units of wall time over fluid solves; ``None`` where none is stored)."""
    per_solve, runs = [], []
    folder = store.directory(case, solver)
    for path in sorted(folder.glob("*/*.json")) if folder.is_dir() else []:
        try:
            doc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        cfg, res = doc.get("config", {}), doc.get("result", {})
        if cfg.get("solver", {}).get("settings") != settings or res.get("status") == "failed":
            continue
        t = res.get("unit_wall_time_s")
        if cfg.get("kind") == "flutter":
            solves = sum(r.get("fluid_solves", 0) for r in res.get("runs", []))
            runs.append(len(res.get("runs", [])))
        else:
            solves = res.get("fluid_solves", 0)
        if t and solves:
            per_solve.append(float(t) / float(solves))
    return (statistics.median(per_solve) if per_solve else None,
            statistics.median(runs) if runs else RUNS_PER_SEARCH)


def plan_sweep(plan: dict, store: ResultsStore, registry=None, force: bool = False) -> SweepPlan:
    """The units a sweep of ``plan`` needs now (nothing is computed) and their estimated cost."""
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

    an = planner.analyse(lookup)
    out.stored = len(stored)
    out.needed = list(an.needed)
    out.adaptive = "stability" in plan["tables"] and not an.complete
    case, solver = plan["case"]["name"], plan["solver"]["name"]
    sec, runs = stored_step_seconds(store, case, solver, plan["solver"]["settings"])
    out.basis = "from this store's units of the same solver and settings"
    if sec is None:
        flow = registry.solver(solver)(**plan["solver"]["settings"])
        hint = getattr(flow, "step_seconds", lambda: None)()
        if hint is not None:
            sec, out.basis = float(hint), f"from {solver}'s own step cost, measured on its development machine: an estimate"
    if sec is not None and math.isfinite(sec):
        out.seconds = sum(_unit_solves(c, runs, registry) for c in out.needed) * sec
    return out


def eta_seconds(elapsed: float, work_done: float, work_total: float) -> float | None:
    """The time left: elapsed times the work left over the work done (``None`` before any is done)."""
    if work_done <= 0 or work_total <= work_done:
        return None if work_done <= 0 else 0.0
    return elapsed * (work_total - work_done) / work_done


__all__ = ["SweepPlan", "eta_seconds", "plan_sweep", "stored_step_seconds"]
