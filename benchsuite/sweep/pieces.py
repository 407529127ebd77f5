"""A sweep's pieces: each call of ``benchsuite sweep`` that computed units, its plan's estimate for
them against what they took, appended to ``<case>/<solver>/pieces.jsonl`` beside the units, so the
evidence of how far a plan holds stays with what it planned."""

from __future__ import annotations

import json
import os
from pathlib import Path

from benchsuite.store import _UMASK, ResultsStore, json_safe, provenance
from benchsuite.sweep.estimate import SweepPlan

__all__ = ["log_piece", "piece_account", "pieces", "pieces_path"]


def pieces_path(store: ResultsStore, case: str, solver: str) -> Path:
    return store.directory(case, solver) / "pieces.jsonl"


def log_piece(store: ResultsStore, case: str, solver: str, piece: dict) -> Path:
    """Append one sweep call's account (:func:`piece_account`) to ``pieces.jsonl``: one line, written
    with one ``write`` in append mode, so pieces running side by side do not interleave."""
    path = pieces_path(store, case, solver)
    path.parent.mkdir(parents=True, exist_ok=True)
    line = (json.dumps(json_safe(piece), sort_keys=True) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666 & ~_UMASK)
    try:
        os.write(fd, line)
    finally:
        os.close(fd)
    return path


def pieces(store: ResultsStore, case: str, solver: str, settings: dict | None = None) -> list[dict]:
    """The logged sweep calls of ``case``/``solver`` (with ``settings``: those of these solver settings
    only), oldest first; an unreadable line (a piece killed while writing) is left out."""
    try:
        lines = pieces_path(store, case, solver).read_text().splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        try:
            doc = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(doc, dict) and (settings is None or doc.get("settings") == settings):
            out.append(doc)
    return out


def piece_account(planned: SweepPlan, outcome, command: str, workers: int, started: str = "") -> dict:
    """One sweep call's account, for the store's ``pieces.jsonl`` (:meth:`ResultsStore.log_piece`):
    what its plan estimated for the units it computed against what they took (each unit's own wall
    time, ``unit_wall_time_s``, summed: worker-seconds, so that waiting for units held elsewhere and
    idle workers do not count), and its whole wall time, with the solver settings it ran (a report
    shows the pieces of its own settings).  Units it computed that the plan did not hold (a stability
    scan's next N) are counted apart, ``unplanned``, and so are those it held without an estimate
    (``unestimated``: no stored cost and no figure from the solver)."""
    estimated, took, unplanned, unestimated = 0.0, 0.0, 0, 0
    for key in outcome.computed_keys:
        rec = outcome.known.get(key)
        t = (getattr(rec, "result", None) or {}).get("unit_wall_time_s")
        if key not in planned.per_unit:
            unplanned += 1
            continue
        e = planned.per_unit[key]
        if e is None or t is None:
            unestimated += 1
            continue
        estimated += e
        took += float(t)
    return {"command": command, "started": started, "provenance": provenance(), "executor": outcome.executor,
            "settings": outcome.plan["solver"]["settings"], "workers": int(workers),
            "threads": planned.threads, "planned_units": len(planned.needed),
            "planned_wall_s": planned.seconds / max(workers, 1) if planned.seconds is not None else None,
            "basis": planned.basis, "computed": outcome.computed, "failed": len(outcome.failures),
            "unplanned": unplanned, "unestimated": unestimated, "estimated_unit_s": estimated, "unit_s": took, "wall_time_s": outcome.wall_time_s}
