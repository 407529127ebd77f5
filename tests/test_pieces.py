"""The sweep's pieces log (benchsuite.sweep.pieces): a call's account from its start line and the
records carrying its id, where it logged no end; hand-written logs and records, no sweep run."""

from __future__ import annotations

import json
import os
import socket

import pytest

from benchsuite.executors import process_start_time
from benchsuite.store import ResultsStore
from benchsuite.sweep.pieces import close_stopped, log_piece, piece_state, pieces, pieces_path, stopped_account

CASE, SOLVER = "typical-section", "theodorsen"


def _start(piece: str, pid: int, started: str | None, host: str | None = None, estimates=None) -> dict:
    return {"event": "start", "piece": piece, "started": "2026-12-24T05:00:00+0000", "settings": {},
            "process": {"host": host or socket.gethostname(), "pid": pid, "started": started},
            "estimates": estimates or {}}


def _record(store: ResultsStore, kind: str, key: str, config: dict, result: dict, piece: str, date: str) -> None:
    folder = store.directory(CASE, SOLVER) / kind
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{key}.json").write_text(json.dumps({"kind": kind, "key": key, "config": {"kind": kind, **config},
                                                    "result": result, "meta": {"piece": piece, "date": date}}))


def test_a_start_without_an_end_is_running_stopped_or_unknown_by_its_process(tmp_path):
    """Its process alive on this host: running; gone (its start time no longer matches): stopped;
    another host's: unknown.  A line of a call from before starts were logged (no ``event``) is kept."""
    store = ResultsStore(tmp_path)
    me = os.getpid()
    log_piece(store, CASE, SOLVER, {"computed": 3, "settings": {}})                       # a legacy account
    log_piece(store, CASE, SOLVER, _start("live", me, process_start_time(me)))
    log_piece(store, CASE, SOLVER, _start("dead", me, "not-this-process"))
    log_piece(store, CASE, SOLVER, _start("far", me, process_start_time(me), host="elsewhere.invalid"))
    got = pieces(store, CASE, SOLVER)
    assert [p.get("computed") for p in got] == [3, 0, 0, 0]
    assert [p.get("state") for p in got] == [None, "running", "stopped", "unknown"]
    assert [bool(p.get("stopped")) for p in got] == [False, False, True, True]
    assert piece_state(_start("x", me, process_start_time(me))) == "running"


def test_a_killed_calls_account_is_frozen_by_the_next_call(tmp_path):
    """A killed call that finished one unit (estimated 10 s, took 12 s), failed another and left a
    search part way after two runs (5 s and 7 s): its account counts the failure apart (not as
    unestimated), the two runs apart, and the wall time up to its last record.  Closed by a later
    call, the account is a line of its own, which a later recomputation of its unit does not change."""
    store = ResultsStore(tmp_path)
    search = {"scheme": "hlm2", "n_per_period": 40}
    other = {"scheme": "ia-rk", "n_per_period": 40}
    log_piece(store, CASE, SOLVER, _start("k", os.getpid(), "gone", estimates={"u1": 10.0, "u2": 20.0}))
    _record(store, "flutter", "u1", search, {"status": "ok", "unit_wall_time_s": 12.0}, "k", "2026-12-24T05:01:00+0000")
    _record(store, "flutter", "u2", {"scheme": "ealm2", "n_per_period": 40}, {"status": "failed"}, "k",
            "2026-12-24T05:02:00+0000")
    _record(store, "flutter-run", "r0", {**search, "vstar": 0.5}, {"wall_time_s": 12.0}, "k", "2026-12-24T05:01:00+0000")
    _record(store, "flutter-run", "r1", {**other, "vstar": 0.5}, {"wall_time_s": 5.0}, "k", "2026-12-24T05:03:00+0000")
    _record(store, "flutter-run", "r2", {**other, "vstar": 0.6}, {"wall_time_s": 7.0}, "k", "2026-12-24T05:04:30+0000")
    acc, = pieces(store, CASE, SOLVER)
    assert acc["state"] == "stopped" and acc["computed"] == 1 and acc["failed"] == 1
    assert acc["unestimated"] == 0 and acc["unplanned"] == 0
    assert (acc["estimated_unit_s"], acc["unit_s"]) == (10.0, 12.0)
    assert (acc["partial_runs"], acc["partial_run_s"]) == (2, 12.0)
    assert acc["wall_time_s"] == pytest.approx(270.0)
    assert close_stopped(store, CASE, SOLVER) == 1 and close_stopped(store, CASE, SOLVER) == 0
    _record(store, "flutter", "u1", search, {"status": "ok", "unit_wall_time_s": 99.0}, "later", "2026-12-24T06:00:00+0000")
    acc2, = pieces(store, CASE, SOLVER)
    assert acc2["unit_s"] == 12.0 and acc2["why"].startswith("its process was gone")
    assert len(pieces_path(store, CASE, SOLVER).read_text().splitlines()) == 2


def test_an_account_without_records_has_no_wall_time():
    acc = stopped_account(_start("none", 1, "gone"), [])
    assert acc["computed"] == 0 and acc["wall_time_s"] is None and acc["partial_runs"] == 0
