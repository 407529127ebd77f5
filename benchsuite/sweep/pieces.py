"""A sweep's pieces: each call of ``benchsuite sweep`` that computed units, its plan's estimate for
them against what they took, appended to ``<case>/<solver>/pieces.jsonl`` beside the units, so the
evidence of how far a plan holds stays with what it planned.

A call logs two lines: ``start`` (its plan's estimate of each unit, before it computes any) and, when
it ends, its account (``end``).  Every record it stores meanwhile carries its id in its provenance
(``meta["piece"]``, from ``BENCHSUITE_PIECE``, which its local workers inherit), so a call stopped
before its end (a kill, a stop of the machine) still has an account: :func:`pieces` rebuilds it from
the records of that id, the units it finished against their estimates and the runs of the searches it
left part way."""

from __future__ import annotations

import json
import os
import socket
import uuid
from datetime import datetime
from pathlib import Path

from benchsuite.executors import PIECE_ENV, process_start_time
from benchsuite.store import _UMASK, ResultsStore, config_key, json_safe, provenance, search_key
from benchsuite.sweep.estimate import SweepPlan, later_key

__all__ = ["PIECE_ENV", "close_piece", "close_stopped", "log_piece", "new_piece", "piece_account", "piece_start",
           "piece_state", "pieces", "pieces_path"]

# PIECE_ENV (benchsuite.executors): the variable naming the sweep call whose records a process stores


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
    only), oldest first: each call's account, or for a call that logged its start and no end, the
    account :func:`stopped_account` rebuilds from its records (``stopped: True``).  An unreadable line
    (a piece killed while writing) is left out."""
    docs = [d for d in _lines(store, case, solver) if settings is None or d.get("settings") == settings]
    starts = {d.get("piece") for d in docs if d.get("event") == "start"}
    ends = {d["piece"]: d for d in docs if d.get("event", "end") == "end" and d.get("piece") in starts}
    out, records = [], None
    for doc in docs:
        if doc.get("event") != "start":
            if doc.get("piece") not in starts:  # a call's account without its start (a line from before starts)
                out.append(doc)
        elif doc["piece"] in ends:            # in the place of its start
            out.append(ends[doc["piece"]])
        else:
            records = _records(store, case, solver) if records is None else records
            state = piece_state(doc)
            out.append(dict(stopped_account(doc, records.get(doc["piece"], [])), state=state,
                            stopped=state != "running"))
    return out


def piece_state(start: dict) -> str:
    """Whether the call that logged ``start`` and no end yet is ``running`` (its process, on this host,
    is alive), ``stopped`` (it is gone: killed) or ``unknown`` (another host's)."""
    proc = start.get("process") or {}
    if proc.get("host") != socket.gethostname() or not proc.get("pid"):
        return "unknown"
    now = process_start_time(int(proc["pid"]))
    if now == "unknown":
        return "unknown"
    return "running" if now is not None and now == proc.get("started") else "stopped"


def close_piece(store: ResultsStore, case: str, solver: str, start: dict, why: str) -> dict:
    """Log the account of a call that logged ``start`` and ends without its own account (it raised,
    was interrupted, or was killed and found so by a later call: ``why``), rebuilt from its records
    now, so that later calls that store over its units do not change it."""
    doc = dict(stopped_account(start, _records(store, case, solver).get(start["piece"], [])), state="stopped",
               why=why)
    log_piece(store, case, solver, doc)
    return doc


def close_stopped(store: ResultsStore, case: str, solver: str) -> int:
    """Close (:func:`close_piece`) every call of this store's ``case``/``solver`` that logged a start
    and no end and whose process is gone; how many."""
    docs = _lines(store, case, solver)
    ended = {d.get("piece") for d in docs if d.get("event", "end") == "end"}
    dead = [d for d in docs if d.get("event") == "start" and d.get("piece") not in ended and piece_state(d) == "stopped"]
    for d in dead:
        close_piece(store, case, solver, d, "its process was gone when a later call started")
    return len(dead)


def _lines(store: ResultsStore, case: str, solver: str) -> list[dict]:
    """The readable lines of the log (one a piece killed while writing it is left out)."""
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
        if isinstance(doc, dict):
            out.append(doc)
    return out


def _records(store: ResultsStore, case: str, solver: str) -> dict[str, list[dict]]:
    """The readable records under ``case``/``solver`` that name the sweep call that stored them, by it."""
    out: dict[str, list[dict]] = {}
    for path in store.directory(case, solver).glob("*/*.json"):
        try:
            doc = json.loads(path.read_text())
            piece = doc["meta"].get("piece")
        except (OSError, ValueError, TypeError, KeyError, AttributeError):
            continue
        if piece and isinstance(doc.get("result"), dict) and isinstance(doc.get("config"), dict):
            out.setdefault(piece, []).append(doc)
    return out


def stopped_account(start: dict, records: list[dict]) -> dict:
    """The account of a call that logged ``start`` and no end, from the ``records`` it stored: the
    units it finished (their estimates against their own wall times, as :func:`piece_account`), the
    runs of the searches it left part way (``partial_runs``, their wall time ``partial_run_s``), and
    its wall time up to the last record it stored (``wall_time_s``)."""
    estimates = start.get("estimates") or {}
    units = [d for d in records if d.get("kind", d["config"].get("kind")) != "flutter-run"]
    finished = {search_key(d["config"]) for d in units}
    runs = [d for d in records if d.get("kind", d["config"].get("kind")) == "flutter-run"
            and search_key(d["config"]) not in finished]
    done = [d for d in units if d["result"].get("status") != "failed"]
    failed = len(units) - len(done)
    estimated, took, unplanned, unestimated = _tally(
        [(d.get("key") or config_key(d["config"]), d["result"].get("unit_wall_time_s")) for d in done], estimates)
    last = max((x for x in (_seconds(d["meta"].get("date")) for d in records) if x is not None), default=None)
    begun = _seconds(start.get("started"))
    return {**{k: v for k, v in start.items() if k not in ("estimates", "event")}, "event": "end", "stopped": True,
            "computed": len(units) - failed, "failed": failed, "unplanned": unplanned, "unestimated": unestimated,
            "estimated_unit_s": estimated, "unit_s": took, "partial_runs": len(runs),
            "partial_run_s": sum(float(d["result"].get("wall_time_s") or 0.0) for d in runs),
            "wall_time_s": None if last is None or begun is None else max(last - begun, 0.0)}


def _tally(units: list[tuple[str, float | None]], estimates: dict) -> tuple[float, float, int, int]:
    """``(estimated, took, unplanned, unestimated)`` of finished units ``(key, own wall time)``
    against the plan's ``estimates`` (key -> seconds or ``None``): the sums over the units that have
    both, and the counts of those the plan did not hold or could not estimate."""
    estimated, took, unplanned, unestimated = 0.0, 0.0, 0, 0
    for key, t in units:
        if key not in estimates:
            unplanned += 1
        elif estimates[key] is None or t is None:
            unestimated += 1
        else:
            estimated, took = estimated + float(estimates[key]), took + float(t)
    return estimated, took, unplanned, unestimated


def _seconds(stamp) -> float | None:
    """Seconds since the epoch of a provenance date (``%Y-%m-%dT%H:%M:%S%z``), ``None`` if it is none."""
    try:
        return datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%S%z").timestamp() if stamp else None
    except (TypeError, ValueError):
        return None


def new_piece(started: str) -> str:
    """A sweep call's id: when it started, on which host, its process, and a random part (two calls
    of one process may start in one second)."""
    return f"{started}/{socket.gethostname()}/{os.getpid()}/{uuid.uuid4().hex[:8]}"


def piece_start(planned: SweepPlan, command: str, workers: int, started: str, settings: dict, piece: str) -> dict:
    """The line a sweep call logs before it computes: its plan's estimate of each unit it will compute."""
    return {"event": "start", "piece": piece, "command": command, "started": started, "provenance": provenance(),
            "process": {"host": socket.gethostname(), "pid": os.getpid(), "started": process_start_time(os.getpid())},
            "settings": settings, "workers": int(workers), "threads": planned.threads,
            "planned_units": len(planned.needed) + len(planned.later),
            "planned_wall_s": planned.seconds / max(workers, 1) if planned.seconds is not None else None,
            "basis": planned.basis, "estimates": dict(planned.per_unit)}


def piece_account(planned: SweepPlan, outcome, command: str, workers: int, started: str = "", piece: str = "") -> dict:
    """One sweep call's account, for the store's ``pieces.jsonl`` (:meth:`ResultsStore.log_piece`):
    what its plan estimated for the units it computed against what they took (each unit's own wall
    time, ``unit_wall_time_s``, summed: worker-seconds, so that waiting for units held elsewhere and
    idle workers do not count), and its whole wall time, with the solver settings it ran (a report
    shows the pieces of its own settings).  Units it computed that the plan did not hold (a stability
    scan's next N) are counted apart, ``unplanned``, and so are those it held without an estimate
    (``unestimated``: no stored cost and no figure from the solver)."""
    def planned_key(key: str) -> str:        # a search the plan held for later: by its scheme and N
        cfg = getattr(outcome.known.get(key), "config", None) or {}
        if key in planned.per_unit or cfg.get("kind") != "flutter":
            return key
        return later_key(cfg)

    estimated, took, unplanned, unestimated = _tally(
        [(planned_key(key), (getattr(outcome.known.get(key), "result", None) or {}).get("unit_wall_time_s"))
         for key in outcome.computed_keys], planned.per_unit)
    return {"event": "end", "piece": piece, "command": command, "started": started, "provenance": provenance(),
            "executor": outcome.executor,
            "settings": outcome.plan["solver"]["settings"], "workers": int(workers),
            "threads": planned.threads, "planned_units": len(planned.needed) + len(planned.later),
            "planned_wall_s": planned.seconds / max(workers, 1) if planned.seconds is not None else None,
            "basis": planned.basis, "computed": outcome.computed, "failed": len(outcome.failures),
            "unplanned": unplanned, "unestimated": unestimated, "estimated_unit_s": estimated, "unit_s": took, "wall_time_s": outcome.wall_time_s}
