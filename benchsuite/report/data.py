"""A sweep's data for its report: the planner's analysis replayed from the store, never recomputed."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchsuite.api import BenchsuiteError
from benchsuite.store import CorruptResult, Record, ResultsStore, search_key
from benchsuite.sweep import Analysis, Planner, is_failed, kept_searches, unit_label
from benchsuite.sweep.pieces import pieces


@dataclass
class SweepData:
    """A sweep's analysis and where its records came from."""

    analysis: Analysis
    corrupt: list = field(default_factory=list)
    missing: list = field(default_factory=list)
    #: (scheme, N) -> the stored runs of a flutter search whose unit is missing (a search part way)
    partial: dict = field(default_factory=dict)
    #: the sweep calls that computed its units, as the store logged them (``ResultsStore.log_piece``)
    pieces: list = field(default_factory=list)

    @property
    def plan(self) -> dict:
        return self.analysis.plan


def collect(analysis: Analysis, corrupt: list | None = None, store: ResultsStore | None = None) -> SweepData:
    """The report's data of ``analysis``; with ``store``, the runs its missing flutter searches have
    stored so far (``partial``), so a report says how far a search that has not finished got."""
    data = SweepData(analysis, list(corrupt or []))
    data.missing = [unit_label(c) for c in analysis.needed + analysis.later]   # later: seeded once their coarser N is
    if store is not None:
        plan = analysis.plan
        data.pieces = pieces(store, plan["case"]["name"], plan["solver"]["name"], plan["solver"]["settings"])
        searches = [c for c in analysis.needed + analysis.later if c["kind"] == "flutter"]
        runs = store.search_runs(analysis.plan["case"]["name"], analysis.plan["solver"]["name"]) if searches else {}
        for cfg in searches:
            found = runs.get(search_key(cfg))
            if found:
                data.partial[(cfg["scheme"], cfg["n_per_period"])] = found
    return data


def load(results: str | Path, case: str, solver: str, registry=None) -> SweepData:
    """The latest sweep of ``case`` with ``solver`` stored under ``results``; replayed, never recomputed."""
    store = ResultsStore(results)
    try:
        manifest = store.load_manifest(case, solver)
    except CorruptResult as exc:
        raise BenchsuiteError(str(exc)) from None
    if manifest is None:
        raise BenchsuiteError(f"no sweep of case {case!r} with solver {solver!r} under {store.root}/: "
                              f"run `benchsuite sweep --case {case} --solver {solver}` first")
    planner = Planner(manifest["plan"], registry)
    corrupt: list[str] = []

    def lookup(cfg: dict) -> Any:
        try:
            return store.load(cfg)
        except CorruptResult as exc:
            corrupt.append(str(exc))
            return None

    return collect(planner.analyse(lookup, kept_searches(store, manifest["plan"])), corrupt, store)


def ok_record(rec: Any) -> Record | None:
    """``rec`` where it is a stored record of a unit that ran, else ``None`` (missing or failed)."""
    return rec if isinstance(rec, Record) and not is_failed(rec) else None


def stability_limits(data: SweepData) -> dict[str, int | None]:
    """Each scheme's accuracy limit (the N from which its runs agree with the converged response), for the
    schemes whose scan is done (``None``: at no N tried): the convergence table marks the roots below it."""
    return {s: ss.accuracy()[0] for s, ss in data.analysis.stability.items() if ss.status == "done"}
