"""What a new user meets around the edges of a run (issue 18), run as a user would: the command's
exit code and its one line, no traceback, no process left behind."""

from __future__ import annotations

import json
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from contextlib import contextmanager

import pytest

from benchsuite.cli import ExitCode, main


def _one_line_error(capsys, *args) -> str:
    rc = main(list(args))
    err = capsys.readouterr().err
    assert rc == ExitCode.USAGE_ERROR, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("item", ["mu=nan", "structure.mu=inf", "case.vstar=nan", "vstar=-inf"])
def test_non_finite_values_are_refused_before_numpy_sees_them(capsys, item):
    err = _one_line_error(capsys, "run", "--case", "typical-section", "--set", item)
    assert "finite" in err or "positive" in err


def test_non_finite_case_file_values_are_refused(tmp_path, capsys):
    from benchsuite_plugins.cases.toml_cases import case_dir

    import re

    src = (case_dir() / "typical-section.toml").read_text()
    f = tmp_path / "bad.toml"
    f.write_text(re.sub(r"(?m)^vstar = .*$", "vstar = nan", src, count=1))
    err = _one_line_error(capsys, "run", "--case", str(f))
    assert "vstar" in err and "finite" in err


def test_a_run_too_large_for_memory_is_refused_with_its_estimate(capsys):
    err = _one_line_error(capsys, "run", "--case", "typical-section", "--n-per-period", "1000000000")
    assert "GiB" in err and "time history" in err


def _descendants(pid: int) -> list[int]:
    parents: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    parents[int(d)] = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parents.items() if pp == p]
        out += kids
        todo += kids
    return out


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@contextmanager
def _sweep_with_workers(tmp_path, **popen):
    """A sweep with the process executor started as a user starts one, once its workers run:
    ``(process, its descendants)``; whatever is left of them is killed at the end."""
    cmd = [sys.executable, "-m", "benchsuite.cli", "sweep", "--case", "typical-section", "--solver", "theodorsen",
           "--schemes", "hlm4,ia-rk", "--n-per-period", "3600,4000", "--results", str(tmp_path / "r"),
           "--reports", str(tmp_path / "p"), "--executor", "process", "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, **popen)
    try:
        procs: list[int] = []
        deadline = time.time() + 60
        while time.time() < deadline and len(procs) < 3:      # fork server, resource tracker, workers
            time.sleep(0.5)
            procs = _descendants(proc.pid)
        assert len(procs) >= 3, f"the sweep started no workers: {procs}"
        time.sleep(1.0)
        yield proc, procs
    finally:
        for p in _descendants(proc.pid):
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass


def _all_gone(procs: list[int]) -> list[int]:
    """Of ``procs``, those still running after 15 s."""
    deadline = time.time() + 15
    while time.time() < deadline and any(_running(p) for p in procs):
        time.sleep(0.5)
    return [p for p in procs if _running(p)]


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the workers")
def test_a_killed_sweep_leaves_no_worker_behind(tmp_path):
    """``kill -9`` of a sweep with the process executor: its workers (children of the fork server),
    the fork server and the resource tracker are all gone within a few seconds (they stayed ten
    minutes and more before the workers watched their sweep)."""
    with _sweep_with_workers(tmp_path, stderr=subprocess.DEVNULL) as (proc, procs):
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        left = _all_gone(procs)
        assert not left, f"processes left behind by the killed sweep: {left}"


# -- where output goes, and paths that cannot take it -----------------------------------------------
SWEEP = ["sweep", "--case", "typical-section", "--solver", "theodorsen", "--schemes", "hlm4", "--n-per-period", "40",
         "--tables", "convergence", "--executor", "serial", "--periods", "6"]


def test_a_sweep_without_reports_writes_to_the_working_folder_not_the_committed_reports(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = main(SWEEP)
    assert rc == ExitCode.OK
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file())
    assert any(w.startswith("out/reports/typical-section/theodorsen/") for w in written)
    assert not any(w.startswith("reports/") for w in written), written


@pytest.mark.parametrize("flag", ["--reports", "--results"])
def test_an_output_path_that_is_a_file_is_refused_before_any_work(tmp_path, capsys, flag, monkeypatch):
    import benchsuite.sweep.execution as execution

    monkeypatch.setattr(execution, "execute_unit", lambda *a, **k: pytest.fail("computed before the path check"))
    f = tmp_path / "a-file"
    f.write_text("x")
    other = "--results" if flag == "--reports" else "--reports"
    err = _one_line_error(capsys, *SWEEP, flag, str(f), other, str(tmp_path / "ok"))
    assert flag in err and "not a directory" in err


def test_run_out_and_the_cache_directory_are_checked_before_the_run(tmp_path, capsys, monkeypatch):
    f = tmp_path / "a-file"
    f.write_text("x")
    err = _one_line_error(capsys, "run", "--case", "typical-section", "--out", str(f))
    assert "--out" in err
    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(f))
    err = _one_line_error(capsys, "run", "--case", "typical-section")
    assert "BENCHSUITE_CACHE_DIR" in err


def test_a_finished_run_is_not_lost_when_its_files_cannot_be_written(tmp_path, capsys, monkeypatch):
    import benchsuite.cli.run as run_cli

    real = run_cli._write_outputs
    calls = []

    def flaky(resp, out):
        calls.append(out)
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        return real(resp, out)

    monkeypatch.setattr(run_cli, "_write_outputs", flaky)
    rc = main(["run", "--case", "typical-section", "--n-per-period", "40", "--periods", "2", "--out",
               str(tmp_path / "o"), "--json"])
    cap = capsys.readouterr()
    assert rc == ExitCode.OK and "No space left" in cap.err and str(calls[1]) in cap.err
    assert sorted(p.suffix for p in calls[1].iterdir()) == [".csv", ".png"]


# -- cost before commitment ----------------------------------------------------------------------------
def test_dry_run_prints_the_plan_and_computes_nothing(tmp_path, capsys, monkeypatch):
    import json

    import benchsuite.sweep.execution as execution

    args = [*SWEEP, "--results", str(tmp_path / "r"), "--reports", str(tmp_path / "p")]
    monkeypatch.setattr(execution, "execute_unit", lambda *a, **k: pytest.fail("a dry run computed"))
    assert main([*args, "--dry-run", "--json"]) == ExitCode.OK
    d = json.loads(capsys.readouterr().out)["plan"]
    assert d["needed"] == 1 and d["stored"] == 0 and d["estimated_seconds"] > 0
    assert d["units"] == ["flutter hlm4 N=40"]
    monkeypatch.undo()
    assert main(args) == ExitCode.OK
    err = capsys.readouterr().err
    assert err.startswith("plan: 1 units to compute now (1 flutter), 0 stored")
    assert main([*args, "--dry-run"]) == ExitCode.OK
    out = capsys.readouterr().out
    assert "plan: 0 units to compute now (nothing), 1 stored and reused" in out
    assert "from this store's units of the same solver and settings" in out


def test_the_plan_counts_fluid_solves_so_an_implicit_adams_step_costs_two(tmp_path):
    """The estimate is fluid solves times seconds a solve: IALM2 (two solves a step) is planned at twice
    HLM2's cost for the same N, from the solver's own figure and from the store's measured units alike
    (there: the stored unit's wall time over its fluid solves, computed here by hand)."""
    import json

    from benchsuite import sweep
    from benchsuite.executors import SerialExecutor
    from benchsuite.simulate import resolve_case
    from benchsuite.store import ResultsStore
    from benchsuite.sweep.estimate import RUNS_PER_SEARCH, plan_sweep

    case = resolve_case("typical-section")
    store = ResultsStore(tmp_path / "r")
    plans = {s: sweep.make_plan(case, "theodorsen", [s], [40], periods=4.0, tables="convergence") for s in ("hlm2", "ialm2")}
    est = {s: plan_sweep(p, store) for s, p in plans.items()}
    assert est["hlm2"].seconds == pytest.approx(40 * 4.0 * RUNS_PER_SEARCH * 3e-5)   # theodorsen's step_seconds
    assert est["ialm2"].seconds == pytest.approx(2 * est["hlm2"].seconds)
    sweep.run_sweep(plans["hlm2"], store, SerialExecutor())
    doc = json.loads(next((tmp_path / "r").rglob("*/flutter/*.json")).read_text())
    # a local sweep keeps its searches' runs in the store: the figure is theirs, each run's wall time
    # over its solves
    runs = [json.loads(p.read_text())["result"] for p in (tmp_path / "r").rglob("*/flutter-run/*.json")]
    assert len(runs) == len(doc["result"]["runs"])
    per_solve = statistics.median(r["wall_time_s"] / r["fluid_solves"] for r in runs)
    again = plan_sweep(plans["ialm2"], store)
    assert "from this store's units" in again.basis
    assert again.seconds == pytest.approx(40 * 4.0 * 2 * len(doc["result"]["runs"]) * per_solve)


def _record(store, n, scheme="hlm2", kind="flutter-run", vstar=None, **result):
    """A stored record of a fake solver's unit: only what the estimate reads."""
    cfg = dict(kind=kind, case={"name": "c"}, solver={"name": "s", "settings": {}}, scheme=scheme,
               n_per_period=n, periods=10.0)
    if vstar is not None:
        cfg["vstar"] = vstar
    store.save(cfg, dict(status="ok", **result))
    return {k: v for k, v in cfg.items() if k != "vstar"} | {"kind": "flutter"}


def test_the_plan_takes_each_n_s_cost_and_resumes_a_search_from_its_stored_runs(tmp_path):
    """Seconds a solve at the stored N, interpolated in log N between stored N (a finer step takes
    fewer pseudo-iterations a solve); runs a search from the searches that found a root only (one
    where every run diverged costs a fraction of whole runs); a search with runs stored plans only
    the whole runs it lacks, at least one.  The figures here by hand."""
    from benchsuite.plugins import default_registry
    from benchsuite.store import ResultsStore
    from benchsuite.store import search_key
    from benchsuite.sweep.estimate import StoredCosts, _unit_seconds, stored_costs

    store = ResultsStore(tmp_path)
    _record(store, 25, vstar=0.30, wall_time_s=750.0, fluid_solves=250)       # 3.0 s a solve
    _record(store, 25, vstar=0.31, wall_time_s=250.0, fluid_solves=125)       # half a run, 2.0 s a solve
    _record(store, 100, scheme="hlm4", vstar=0.30, wall_time_s=1000.0, fluid_solves=1000)   # 1.0 s a solve
    fast = {"flutter_speed_index": 0.3, "runs": [{}] * 5, "unit_wall_time_s": 1.0}
    _record(store, 100, scheme="hlm4", kind="flutter", **fast)                # a root in 5 runs
    _record(store, 25, scheme="ealm2", kind="flutter", flutter_speed_index=None, runs=[{}] * 10)  # unstable
    c = stored_costs(store, "c", "s", {})
    assert c.per_solve == {1: {25: 2.5, 100: 1.0}} and c.runs_per_search == 5.0
    assert c.seconds_a_solve(50) == pytest.approx(2.5 + 0.5 * (1.0 - 2.5))   # halfway in log N
    assert (c.seconds_a_solve(10), c.seconds_a_solve(400)) == (2.5, 1.0)
    reg = default_registry()
    hlm2_25 = _record(store, 25, vstar=0.32, wall_time_s=3.0, fluid_solves=1)   # a third run's solve
    c = stored_costs(store, "c", "s", {})
    # its search holds 250 + 125 + 1 solves of a whole run's 250: 5 - 1.504 runs left, at the
    # median of 3.0, 2.0 and 3.0 s a solve
    assert _unit_seconds(hlm2_25, c, None, reg) == pytest.approx((5 - 376 / 250) * 250 * 3.0)
    other = dict(hlm2_25, scheme="hlm4")                                        # nothing stored: 5 runs
    assert _unit_seconds(other, c, None, reg) == pytest.approx(5 * 250 * 3.0)
    done = StoredCosts(per_solve={1: {25: 2.0}}, runs_per_search=2.0,
                       done={search_key(other): 2000.0})                       # 8 runs' worth already
    assert _unit_seconds(other, done, None, reg) == pytest.approx(1 * 250 * 2.0)


def test_the_plan_counts_a_search_s_runs_from_the_searches_that_started_as_near_their_roots(tmp_path):
    """A search started near its expected root (the same scheme's stored root at the nearest N) is
    planned at the runs of the stored searches that started about as near theirs (within a factor of
    3 in relative distance, 1e-4 the least), not at the median of all: the AGARD sweep's HLM4 at
    N = 100, started 3e-5 from N = 50's root, took 2 runs where the median of all was 4, and its plan
    of 4 missed the factor of 2.  By hand: searches from 1e-5 (2 runs), 2e-3 and 4e-3 (4, 6), 0.2 (9)."""
    from benchsuite.plugins import default_registry
    from benchsuite.store import ResultsStore
    from benchsuite.sweep.estimate import _unit_seconds, stored_costs

    store = ResultsStore(tmp_path)
    _record(store, 50, vstar=0.30, wall_time_s=500.0, fluid_solves=500)                          # 1 s a solve

    def search(scheme, n, start, root, runs):
        cfg = dict(kind="flutter", case={"name": "c"}, solver={"name": "s", "settings": {}}, scheme=scheme,
                   n_per_period=n, periods=10.0, vstar_guess=start)
        store.save(cfg, dict(status="ok", flutter_speed_index=root, runs=[{}] * runs, unit_wall_time_s=1.0))
        return cfg

    search("hlm4", 50, 0.400004, 0.4, 2)
    search("ia-rk", 50, 0.4008, 0.4, 4)
    search("hlm2", 50, 0.4016, 0.4, 6)
    search("ca-rk", 50, 0.48, 0.4, 9)
    c = stored_costs(store, "c", "s", {})
    assert c.runs_per_search == 5.0                                     # the median of all: 2, 4, 6, 9
    fine = lambda scheme, start: dict(kind="flutter", case={"name": "c"}, solver={"name": "s", "settings": {}},
                                      scheme=scheme, n_per_period=100, periods=10.0, vstar_guess=start)
    assert c.expected_runs(fine("hlm4", 0.40001)) == 2.0                # 2.5e-5 from N = 50's root: as hlm4's
    assert c.expected_runs(fine("ia-rk", 0.4012)) == 5.0                # 3e-3: the 2e-3 and 4e-3 searches
    assert c.expected_runs(fine("ca-rk", 0.44)) == 9.0                  # 0.1: the 0.2 search alone
    assert c.expected_runs(fine("hlm4", 0.412)) == 5.0                  # 3e-2: none alike, all of them
    assert c.expected_runs(fine("ealm2", 0.4)) == 5.0                   # no root of its own: all of them
    assert _unit_seconds(fine("hlm4", 0.40001), c, None, default_registry()) == pytest.approx(2 * 1000 * 1.0)


def test_the_plan_times_a_sweep_from_runs_on_as_many_threads_as_its_workers_give(tmp_path):
    """A flow solver with threads of its own (Taichi's) runs on its worker's share of the cores: the
    plan takes the stored runs on as many threads (their ``threads``, or for older runs CPU over wall
    time), else the nearest count's scaled by the assumed gain of a thread.  Figures by hand."""
    from benchsuite.store import ResultsStore
    from benchsuite.sweep.estimate import THREAD_GAIN, run_threads, stored_costs

    store = ResultsStore(tmp_path)
    _record(store, 50, vstar=0.30, wall_time_s=1000.0, cpu_time_s=990.0, fluid_solves=500)    # 1 thread, 2.0 s
    _record(store, 50, vstar=0.31, wall_time_s=400.0, cpu_time_s=740.0, fluid_solves=500)     # 2 (1.85), 0.8 s
    _record(store, 50, vstar=0.32, wall_time_s=300.0, threads=4, cpu_time_s=300.0, fluid_solves=500)  # says 4
    assert [run_threads(r) for r in ({"cpu_time_s": 0.7, "wall_time_s": 1.0}, {"threads": 3}, {})] == [1, 3, 1]
    c = stored_costs(store, "c", "s", {})
    assert c.per_solve == {1: {50: 2.0}, 2: {50: 0.8}, 4: {50: 0.6}}
    assert (c.seconds_a_solve(50, 1), c.seconds_a_solve(50, 2)) == (2.0, 0.8)
    assert c.seconds_a_solve(50, 3) == pytest.approx(0.8 * (1 + THREAD_GAIN) / (1 + 2 * THREAD_GAIN))
    assert c.seconds_a_solve(50, 8) == pytest.approx(0.6 * (1 + 3 * THREAD_GAIN) / (1 + 7 * THREAD_GAIN))
    # one thread at N = 25 and 100 too: two threads at 100 is one thread's figure there times the
    # two counts' ratio at the N they share (0.8 / 2.0 at 50), not two threads' 50 carried over
    _record(store, 25, vstar=0.33, wall_time_s=1500.0, cpu_time_s=1400.0, fluid_solves=500)  # 3.0 s
    _record(store, 100, vstar=0.34, wall_time_s=500.0, cpu_time_s=480.0, fluid_solves=500)   # 1.0 s
    c = stored_costs(store, "c", "s", {})
    assert c.seconds_a_solve(100, 2) == pytest.approx(1.0 * 0.8 / 2.0)
    assert c.seconds_a_solve(35, 2) == pytest.approx((3.0 + (2.0 - 3.0) * math.log(35 / 25) / math.log(2)) * 0.4)


def test_a_run_keeps_the_threads_its_flow_solver_ran_on():
    """Each run's summary says on how many threads its flow solver ran (the estimate compares like with
    like): the linear model on the calling thread, a solver saying two, two."""
    from benchsuite.search_runs import run_summary
    from benchsuite.simulate import make_solver, resolve_case, simulate

    case = resolve_case("typical-section")
    flow = make_solver(case, "theodorsen", {})
    r = simulate(case, flow, "hlm2", vstar=case.vstar, n_per_period=20, periods=1)
    assert r.threads == 1 and run_summary(r, 0.0)["threads"] == 1 and r.summary()["threads"] == 1
    flow.threads = lambda: 2
    assert simulate(case, flow, "hlm2", vstar=case.vstar, n_per_period=20, periods=1).threads == 2


def test_a_worker_gives_a_threaded_flow_solver_its_share_of_the_cores(monkeypatch):
    """Two local workers on two cores each give Taichi one thread (not two each: four threads on two
    cores); a user's own setting comes first."""
    import os

    from benchsuite import executors
    from benchsuite_plugins.flow.fv.taichi_setup import planned_threads

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(executors, "limit_blas_threads", lambda n=1: n)   # the test process keeps its BLAS
    assert (executors.worker_threads(1), executors.worker_threads(2), executors.worker_threads(3)) == (2, 1, 1)
    for name in ("BENCHSUITE_TAICHI_THREADS", executors.THREADS_ENV):
        monkeypatch.setenv(name, "0")                         # recorded, so the test leaves them as they were
        monkeypatch.delenv(name)
    assert planned_threads(2) == 2
    executors._worker_init(threads=1)
    assert os.environ[executors.THREADS_ENV] == "1" and planned_threads(2) == 1
    monkeypatch.setenv("BENCHSUITE_TAICHI_THREADS", "2")
    assert planned_threads(2) == 2
    executors._worker_init(threads=5)                          # set already: left as it is
    assert os.environ[executors.THREADS_ENV] == "1"
    from benchsuite_plugins.flow.fv.driver import DualTimeSolver

    assert DualTimeSolver.planned_threads(2, {}) == 2 and DualTimeSolver.planned_threads(2, {"arch": "cuda"}) == 1


def test_the_eta_is_the_elapsed_time_scaled_by_the_work_left():
    from benchsuite.sweep.estimate import eta_seconds

    assert eta_seconds(10.0, 0.0, 5.0) is None            # nothing computed yet: no estimate, not a guess
    assert eta_seconds(10.0, 1.0, 4.0) == pytest.approx(30.0)
    assert eta_seconds(10.0, 4.0, 4.0) == 0.0


# -- help and defaults ---------------------------------------------------------------------------------
def test_help_says_what_each_option_is_and_where_keys_are_listed(capsys):
    from benchsuite.cli import build_parser

    helps = {}
    for command in ("list", "run", "sweep"):
        with pytest.raises(SystemExit):
            build_parser().parse_args([command, "--help"])
        helps[command] = " ".join(capsys.readouterr().out.split())
    assert "what to list" in helps["list"] and "print one JSON object" in helps["list"]
    assert "speed index V* = U / (b omega_alpha sqrt(mu)) of the run" in helps["run"]
    for command in ("run", "sweep"):
        assert "benchsuite list solvers" in helps[command]
    assert "out/reports/, a working folder" in helps["sweep"]


def test_a_mistyped_subcommand_gets_the_closest_one(capsys):
    err = _one_line_error(capsys, "lsit")
    assert "did you mean 'list'?" in err


def test_the_linear_case_run_on_its_defaults_decays(capsys):
    import json

    assert main(["run", "--case", "typical-section", "--json"]) == ExitCode.OK
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "ok" and d["growth_rate"] < 0


def test_tables_in_a_log_are_not_cut_to_eighty_columns():
    out = subprocess.run([sys.executable, "-m", "benchsuite.cli", "list", "schemes"], capture_output=True, text=True,
                         env={**os.environ, "COLUMNS": ""})
    assert out.returncode == 0
    assert max(len(line) for line in out.stdout.splitlines()) > 80
    assert "Runge-Kutta" in out.stdout or "RK4" in out.stdout


def test_a_flutter_error_below_the_search_resolution_is_not_a_measured_zero(capsys):
    """`benchsuite flutter` started at the exact reference: the error is reported with the search's
    resolution (1e-8, the sweep's and now everyone's), and below it as "< 1e-08", never a bare 0."""
    import json

    rc = main(["flutter", "--case", "typical-section", "--scheme", "hlm4", "--n-per-period", "400", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == ExitCode.OK and d["relative_error_resolution"] == 1e-8
    e = d["relative_error"]
    assert d["relative_error_text"] == ("< 1e-08" if abs(e) < 1e-8 else f"{e:+.3e}")
    assert e != 0.0


def test_the_plan_counts_a_failed_unit_as_one_to_compute(tmp_path):
    """A stored failure is recomputed by the sweep, so its plan counts it to compute, not as stored."""
    from benchsuite.simulate import resolve_case
    from benchsuite.store import ResultsStore
    from benchsuite.sweep import make_plan
    from benchsuite.sweep.estimate import plan_sweep

    plan = make_plan(resolve_case("typical-section"), "theodorsen", ["hlm4"], [40], periods=6.0, tables="convergence")
    store = ResultsStore(tmp_path)
    (cfg,) = plan_sweep(plan, store).needed
    store.save(cfg, {"status": "failed", "error": "made up", "traceback": ""})
    again = plan_sweep(plan, store)
    assert len(again.needed) == 1 and again.stored == 0


def test_the_plan_says_which_units_another_sweep_is_computing(tmp_path):
    """A second sweep on a store is told, before it starts, how many of its units the first holds."""
    from benchsuite.simulate import resolve_case
    from benchsuite.store import ResultsStore
    from benchsuite.sweep import make_plan
    from benchsuite.sweep.estimate import plan_sweep

    plan = make_plan(resolve_case("typical-section"), "theodorsen", ["hlm4"], [40, 80], periods=6.0,
                     tables="convergence")
    store = ResultsStore(tmp_path)
    first, _ = plan_sweep(plan, store).needed
    held = store.claim(first)
    try:
        told = plan_sweep(plan, store)
        assert len(told.needed) == 2 and told.elsewhere == 1
        assert "1 of them another sweep on this store is computing now" in told.text()
    finally:
        held.release()
    assert plan_sweep(plan, store).elsewhere == 0


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the workers")
def test_a_terminated_sweep_stops_as_an_interrupted_one_and_accounts_its_piece(tmp_path):
    """``kill`` (SIGTERM) of a sweep with the process executor stops it as Ctrl-C does: exit 130, the
    "interrupted" line, its workers gone, and its piece closed in ``pieces.jsonl`` as interrupted (a
    sweep run in the background from a script has SIGINT ignored, so ``kill`` is how it is stopped;
    before, the sweep died at once and its workers lingered with its output open)."""
    with _sweep_with_workers(tmp_path, stderr=subprocess.PIPE, text=True) as (proc, procs):
        os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130 and "interrupted" in err
        assert not _all_gone(procs)
        lines = [json.loads(x) for x in
                 (tmp_path / "r" / "typical-section" / "theodorsen" / "pieces.jsonl").read_text().splitlines()]
        assert [x.get("why") for x in lines if x.get("event") == "end"] == ["interrupted"]
