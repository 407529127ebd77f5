import json
import subprocess
import sys

import pytest

from benchsuite.cli import ExitCode, main

FAST = ["--case", "typical-section", "--n-per-period", "40", "--periods", "3"]


def run_json(capsys, *args):
    rc = main([*args, "--json"])
    out = capsys.readouterr().out
    return rc, json.loads(out)


def test_list_json(capsys):
    rc, data = run_json(capsys, "list")
    assert rc == ExitCode.OK
    assert {"hlm4", "ia-rk"} <= {r["name"] for r in data["schemes"]}
    assert "theodorsen" in {r["name"] for r in data["solvers"]}
    assert "isogai-a" in {r["name"] for r in data["cases"]}


def test_list_table(capsys):
    assert main(["list", "schemes"]) == 0
    assert "hlm4" in capsys.readouterr().out


def test_run_json_fields(capsys):
    rc, d = run_json(capsys, "run", "--scheme", "ia-rk", "--vstar", "0.4", *FAST)
    assert rc == ExitCode.OK
    for key in ("case", "solver", "scheme", "n_per_period", "vstar", "status", "growth_rate", "fluid_solves", "wall_time_s"):
        assert key in d
    assert d["scheme"] == "ia-rk" and d["n_per_period"] == 40 and d["status"] == "ok"
    assert d["growth_rate"] < 0


def test_run_defaults_come_from_the_case(capsys):
    """Every option but the solver defaults from the case (the solver here: the fast linear one)."""
    rc, d = run_json(capsys, "run", "--scheme", "hlm4", "--solver", "theodorsen")
    assert rc == ExitCode.OK
    assert d["case"] == "isogai-a" and d["n_per_period"] == 40 and d["periods"] == 10 and d["vstar"] == 0.81


@pytest.mark.slow
def test_run_on_defaults_is_the_main_job(capsys):
    """``benchsuite run --scheme hlm4`` needs nothing else: Isogai Case A on euler2d, N = 40, 10 periods."""
    rc, d = run_json(capsys, "run", "--scheme", "hlm4")
    assert rc == ExitCode.OK
    assert d["case"] == "isogai-a" and d["solver"] == "euler2d" and d["n_per_period"] == 40
    assert d["status"] == "ok" and abs(d["growth_rate"]) < 0.01   # near the flutter point V* = 0.81


def test_flutter_json(capsys):
    rc, d = run_json(capsys, "flutter", "--scheme", "hlm4", "--case", "typical-section", "--n-per-period", "100")
    assert rc == ExitCode.OK
    assert d["status"] == "ok"
    assert d["flutter_speed_index"] == pytest.approx(d["reference_flutter_speed_index"], rel=2e-3)
    assert d["runs"] >= 2 and d["flutter_frequency"] > 0


def test_flutter_keeps_its_runs_and_resumes_from_them(capsys, tmp_path, monkeypatch):
    """``--results DIR``: each run of the search is stored as it finishes; the same search again runs
    nothing and finds the same root (a stopped 3D search, an hour of runs, resumes where it stopped).
    ``--xtol`` and ``--first-step`` reach the search; a case's published point at its Mach number and
    mass ratio is compared with the root (here a made-up one, 0.5 and 0.6: differences by hand)."""
    import benchsuite.flutter as flutter
    from benchsuite_plugins.cases.toml_cases import case_dir

    case = tmp_path / "ts.toml"
    case.write_text((case_dir() / "typical-section.toml").read_text() + "\n[published]\nsource = \"a test\"\n"
                    "[[published.flutter_points]]\nmach = 0.0\nmu = 20.0\nflutter_speed_index = 0.5\n"
                    "frequency_ratio = 0.6\n")
    args = ["flutter", "--case", str(case), "--n-per-period", "40", "--periods", "4", "--xtol", "1e-4",
            "--first-step", "0.05", "--results", str(tmp_path / "runs")]
    rc, d = run_json(capsys, *args)
    assert rc == ExitCode.OK and d["status"] == "ok"
    stored = list((tmp_path / "runs" / "flutter-run").glob("*.json"))
    assert len(stored) == d["runs"] >= 2
    assert d["published_flutter_speed_index"] == 0.5 and d["published_source"] == "a test"
    assert d["published_difference"] == pytest.approx(d["flutter_speed_index"] / 0.5 - 1.0)
    assert d["published_frequency_difference"] == pytest.approx(d["flutter_frequency"] / 0.6 - 1.0)
    rc, finer = run_json(capsys, *args[:7], *args[9:-2])      # the default xtol 1e-8, nothing stored: more runs
    assert finer["runs"] > d["runs"] and len(list((tmp_path / "runs" / "flutter-run").glob("*.json"))) == len(stored)
    monkeypatch.setattr(flutter, "simulate", lambda *a, **k: pytest.fail("a stored run was recomputed"))
    rc, again = run_json(capsys, *args)
    assert rc == ExitCode.OK and again["flutter_speed_index"] == d["flutter_speed_index"]


def test_set_overrides_solver_and_structure(capsys):
    """An accepted --set is applied: each override alone changes the run (the same run with its
    default gives another response), and both together give what the API gives with both."""
    from benchsuite.simulate import make_solver, resolve_case, simulate

    def growth(*sets):
        rc, d = run_json(capsys, "run", "--scheme", "hlm2", *FAST, *sets)
        assert rc == 0 and d["status"] == "ok"
        return d["growth_rate"]

    base = growth()
    solver_only = growth("--set", "time_order=2")
    mu_only = growth("--set", "structure.mu=30")
    both = growth("--set", "time_order=2", "--set", "structure.mu=30")
    assert len({base, solver_only, mu_only, both}) == 4
    import dataclasses

    case = resolve_case("typical-section")
    case = dataclasses.replace(case, structure={**case.structure, "mu": 30.0})
    r = simulate(case, make_solver(case, "theodorsen", {"time_order": 2}), "hlm2", vstar=case.vstar,
                 n_per_period=40, periods=3)
    assert both == pytest.approx(r.identify().growth_rate, rel=1e-12)


def test_out_writes_csv_and_png(tmp_path, capsys):
    rc, d = run_json(capsys, "run", "--scheme", "hlm4", *FAST, "--out", str(tmp_path))
    assert rc == 0
    files = sorted(p.suffix for p in tmp_path.iterdir())
    assert files == [".csv", ".png"]


BAD = [
    (["run", "--scheme", "hml4"], "did you mean 'hlm4'"),
    (["run", "--scheme", "hlm4", "--n-per-period", "2"], "minimum"),
    (["run", "--vstar", "-1"], "positive"),
    (["run", "--periods", "0"], "positive"),
    (["run", "--case", "no-such-case"], "unknown case"),
    (["run", "--solver", "nope"], "unknown flow solver"),
    (["run", "--set", "bogus=1"], "known:"),
    (["run", "--set", "time_order=5"], "not one of"),
    (["flutter", "--scheme", "hlm4", "--n-per-period", "1"], "minimum"),
    (["flutter", "--search-start", "0.3"], "benchsuite flutter: unrecognized arguments: --search-start 0.3"),
    (["--bogus", "list"], "benchsuite: unrecognized arguments: --bogus"),
]


@pytest.mark.parametrize("argv,needle", BAD)
def test_bad_input_is_one_line_and_exit_2(argv, needle, capsys):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == ExitCode.USAGE_ERROR
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("text,needle", [
    ('name = "x"\n', "missing key 'default_solver'"),
    ('name = "x"\ndefault_solver = "theodorsen"\nmach = 0.5\nvstar = "fast"\n[structure]\n', "key 'vstar' should be a number"),
    ('name = "x"\ndefault_solver = "theodorsen"\nmach = 0.5\nvstar = 1.0\n[structure]\na = 0.1\n', "lacks 'x_alpha'"),
    ('name = "x"\ndefault_solver = "theodorsen"\nmach = 0.5\nvstar = 1.0\nspeed = 3\n[structure]\n', "unknown key 'speed'"),
    ("name = [\n", "not valid TOML"),
])
def test_malformed_case_file(tmp_path, capsys, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    rc = main(["run", "--case", str(f)])
    err = capsys.readouterr().err
    assert rc == ExitCode.USAGE_ERROR
    assert needle in err and "bad.toml" in err


def test_case_file_path_runs(tmp_path, capsys):
    from benchsuite_plugins.cases.toml_cases import case_dir

    src = (case_dir() / "typical-section.toml").read_text().replace('name = "typical-section"', 'name = "my-section"')
    f = tmp_path / "mine.toml"
    f.write_text(src)
    rc, d = run_json(capsys, "run", "--case", str(f), "--n-per-period", "40", "--periods", "2")
    assert rc == 0 and d["case"] == "my-section"


def test_console_script_installed():
    """The installed ``benchsuite`` script (beside this interpreter, as pip puts it) runs."""
    import shutil
    from pathlib import Path

    script = Path(sys.executable).with_name("benchsuite")
    exe = str(script) if script.exists() else shutil.which("benchsuite")
    assert exe, "no benchsuite console script installed beside the interpreter or on PATH"
    out = subprocess.run([exe, "list", "cases", "--json"], capture_output=True, text=True)
    assert out.returncode == 0 and "typical-section" in out.stdout


def test_environment_setting_precedence(monkeypatch, capsys):
    monkeypatch.setenv("BENCHSUITE_SCHEME", "ealm2")
    rc, d = run_json(capsys, "run", *FAST)
    assert d["scheme"] == "ealm2"
    rc, d = run_json(capsys, "run", "--scheme", "hlm2", *FAST)
    assert d["scheme"] == "hlm2"


def test_order_subcommand(capsys):
    """``order`` defaults to the case every other command defaults to, on the linear solver."""
    rc, d = run_json(capsys, "order", "--schemes", "hlm4,ca-rk", "--n-list", "50,100")
    assert rc == 0 and d["case"] == "isogai-a" and d["solver"] == "theodorsen"
    got = {r["scheme"]: r["observed_order"] for r in d["orders"]}
    assert abs(got["hlm4"] - 4) < 0.3 and abs(got["ca-rk"] - 1) < 0.3


def test_order_needs_a_linear_solver(capsys, monkeypatch):
    from benchsuite_plugins.flow.theodorsen import Theodorsen

    monkeypatch.setattr(Theodorsen, "monolithic_matrix", lambda self, *a: None)
    assert main(["order", "--schemes", "hlm4"]) == ExitCode.USAGE_ERROR
    assert "not linear" in capsys.readouterr().err


def test_sweep_xtol_and_first_step_reach_every_search(tmp_path, capsys):
    """``sweep --xtol --first-step``: the plan's and every flutter unit's search carry them (so the
    units are their own), the searches stop at the looser tolerance in fewer runs, and the root moves by
    less than that tolerance (the case's reference: its exact linear flutter point)."""
    import json as _json

    from benchsuite.store import ResultsStore

    def sweep(*extra):
        res = tmp_path / ("r" + "".join(extra).replace("-", "").replace(".", ""))
        rc = main(["sweep", "--case", "typical-section", "--solver", "theodorsen", "--schemes", "hlm2",
                   "--n-per-period", "40", "--tables", "convergence", "--executor", "serial", "--results", str(res),
                   "--reports", str(tmp_path / "rep"), "--no-report", "--json", *extra])
        capsys.readouterr()
        assert rc == ExitCode.OK
        recs = [r for r in (_json.loads(p.read_text()) for p in res.rglob("*.json")) if r.get("kind") == "flutter"]
        assert len(recs) == 1
        return recs[0]

    tight, loose = sweep(), sweep("--xtol", "1e-4", "--first-step", "0.02")
    assert tight["config"]["search"]["xtol"] == 1e-8 and tight["config"]["search"]["step"] == 0.01
    assert loose["config"]["search"]["xtol"] == 1e-4 and loose["config"]["search"]["step"] == 0.02
    assert loose["result"]["n_runs"] < tight["result"]["n_runs"]
    v0, v1 = tight["result"]["flutter_speed_index"], loose["result"]["flutter_speed_index"]
    assert abs(v1 / v0 - 1.0) < 1e-4
    assert main(["sweep", "--case", "typical-section", "--xtol", "0", "--dry-run"]) == ExitCode.USAGE_ERROR


def test_each_sweep_call_logs_its_plan_against_what_its_units_took(tmp_path, capsys):
    """A call that computes units appends its account to the store's ``pieces.jsonl``: the plan's
    estimate for the units it computed (the plan's own per-unit figures, taken here before the call)
    and their own wall times summed (from their records); a call that computes nothing logs nothing;
    the report prints each call with the ratio."""
    import json as _json

    from benchsuite.simulate import resolve_case
    from benchsuite.store import ResultsStore
    from benchsuite.sweep import make_plan
    from benchsuite.sweep.estimate import plan_sweep

    res, rep = tmp_path / "res", tmp_path / "rep"
    base = ["sweep", "--case", "typical-section", "--solver", "theodorsen", "--tables", "convergence", "--schemes",
            "hlm2", "--executor", "serial", "--results", str(res), "--reports", str(rep)]
    assert main([*base, "--n-per-period", "40", "--no-report"]) == ExitCode.OK
    store = ResultsStore(res)
    plan = make_plan(resolve_case("typical-section"), "theodorsen", ["hlm2"], [40, 80], tables="convergence")
    before = plan_sweep(plan, store, workers=1)
    assert len(before.needed) == 1 and before.per_unit[next(iter(before.per_unit))] > 0
    assert main([*base, "--n-per-period", "40,80"]) == ExitCode.OK
    assert main([*base, "--n-per-period", "40,80", "--no-report"]) == ExitCode.OK          # all stored
    from benchsuite.sweep.pieces import log_piece, pieces as logged

    pieces = logged(store, "typical-section", "theodorsen")
    assert [p["computed"] for p in pieces] == [1, 1]
    unit = next(r for r in res.rglob("flutter/*.json") if _json.loads(r.read_text())["config"]["n_per_period"] == 80)
    took = _json.loads(unit.read_text())["result"]["unit_wall_time_s"]
    last = pieces[-1]
    assert last["estimated_unit_s"] == pytest.approx(sum(before.per_unit.values()))
    assert last["unit_s"] == pytest.approx(took) and last["unplanned"] == 0 and last["workers"] == 1
    assert "--n-per-period 40,80" in last["command"] and last["provenance"]["hostname"]
    assert last["started"] <= last["provenance"]["date"] and last["settings"] == plan["solver"]["settings"]
    text = (rep / "typical-section" / "theodorsen" / "report.md").read_text()
    assert "## The sweep's pieces" in text and f"| {took / last['estimated_unit_s']:.2f} |" in text
    from benchsuite import report

    log_piece(store, "typical-section", "theodorsen", dict(last, settings={"time_order": 1}))  # another sweep's
    assert len(report.load(res, "typical-section", "theodorsen").pieces) == 2


def test_a_sweep_call_stopped_part_way_is_accounted_from_the_records_it_stored(tmp_path, monkeypatch, capsys):
    """A call stopped after one unit and two runs of the next search (an interrupt here; a kill leaves
    the same files) logged its start and no end: its account comes from the records carrying its id,
    the finished unit against its own estimate, the two runs apart.  The next call resumes the search
    from its two runs and logs an end of its own."""
    import json as _json
    import os as _os

    import benchsuite.store as store_mod
    from benchsuite.simulate import resolve_case
    from benchsuite.store import ResultsStore
    from benchsuite.sweep import make_plan
    from benchsuite.sweep.estimate import plan_sweep
    from benchsuite.sweep.pieces import PIECE_ENV, pieces

    res, rep = tmp_path / "res", tmp_path / "rep"
    base = ["sweep", "--case", "typical-section", "--solver", "theodorsen", "--tables", "convergence", "--schemes",
            "hlm2,ia-rk", "--n-per-period", "40", "--executor", "serial", "--results", str(res), "--reports", str(rep)]
    assert main(["sweep", "--case", "typical-section", "--solver", "theodorsen", "--tables", "convergence",
                 "--schemes", "ia-rk", "--n-per-period", "80", "--executor", "serial", "--results", str(res),
                 "--no-report"]) == ExitCode.OK          # a stored unit, so that the plan has costs to go by
    store = ResultsStore(res)
    plan = make_plan(resolve_case("typical-section"), "theodorsen", ["hlm2", "ia-rk"], [40], tables="convergence")
    before = plan_sweep(plan, store, workers=1)
    assert len(before.needed) == 2 and all(v > 0 for v in before.per_unit.values())
    real, searches = store_mod.stored_runs, {}

    def stopping(st, cfg, history=None):
        cache = real(st, cfg, history)

        def run(v, compute):
            out = cache(v, compute)
            searches[cfg["scheme"]] = searches.get(cfg["scheme"], 0) + 1
            if len(searches) == 2 and searches[cfg["scheme"]] == 2:
                raise KeyboardInterrupt               # the second search, after its second run
            return out
        return run

    monkeypatch.setattr(store_mod, "stored_runs", stopping)
    assert main(base) == ExitCode.INTERRUPTED
    assert PIECE_ENV not in _os.environ
    logged = pieces(store, "typical-section", "theodorsen")
    first, stopped = logged
    assert not first.get("stopped") and stopped["stopped"] and stopped["event"] == "end"
    done = [_json.loads(p.read_text()) for p in res.rglob("flutter/*.json")]
    mine = [d for d in done if d["meta"].get("piece") == stopped["piece"]]
    assert len(mine) == 1 and stopped["computed"] == 1 and stopped["partial_runs"] == 2
    assert stopped["estimated_unit_s"] == pytest.approx(before.per_unit[mine[0]["key"]])
    assert stopped["unit_s"] == pytest.approx(mine[0]["result"]["unit_wall_time_s"])
    assert stopped["partial_run_s"] > 0 and stopped["wall_time_s"] >= 0
    monkeypatch.setattr(store_mod, "stored_runs", real)
    assert main(base) == ExitCode.OK
    logged = pieces(store, "typical-section", "theodorsen")
    assert [bool(p.get("stopped")) for p in logged] == [False, True, False] and logged[-1]["computed"] == 1
    text = (rep / "typical-section" / "theodorsen" / "report.md").read_text()
    assert "stopped before its end, 2 runs of searches left part way" in text


def test_sweep_stored_only_reports_the_whole_sweep_from_its_pieces(tmp_path, capsys):
    """Pieces of a sweep (a scheme each) then ``--stored-only`` with the whole sweep's arguments: the
    manifest and the reports are the whole sweep's, the units no piece ran shown missing, and nothing
    is computed (no unit added to the store)."""
    import json as _json

    res, rep = tmp_path / "res", tmp_path / "rep"
    base = ["sweep", "--case", "typical-section", "--solver", "theodorsen", "--tables", "convergence",
            "--executor", "serial", "--results", str(res), "--reports", str(rep)]
    for piece in ("hlm2", "ia-rk"):
        assert main([*base, "--schemes", piece, "--n-per-period", "40", "--no-report"]) == ExitCode.OK
    units = sorted(p.name for p in res.rglob("flutter/*.json"))
    assert len(units) == 2
    capsys.readouterr()
    assert main([*base, "--schemes", "hlm2,ia-rk", "--n-per-period", "40,80", "--stored-only", "--json"]) == ExitCode.OK
    out = _json.loads(capsys.readouterr().out)
    assert out["counts"] == {"total": 2, "reused": 2, "computed": 0, "failed": 0}
    assert sorted(p.name for p in res.rglob("flutter/*.json")) == units
    manifest = _json.loads((res / "typical-section" / "theodorsen" / "sweep.json").read_text())
    assert manifest["status"] == "incomplete" and manifest["plan"]["schemes"] == ["hlm2", "ia-rk"]
    assert manifest["plan"]["n_per_period"] == [40, 80]
    text = (rep / "typical-section" / "theodorsen" / "report.md").read_text()
    assert "missing" in text and "the same command without `--stored-only` computes them" in text
    assert main([*base, "--stored-only", "--force"]) == ExitCode.USAGE_ERROR


def test_a_sweep_writing_to_a_log_says_each_run_of_a_search_as_it_ends(tmp_path, capsys):
    """Where stderr is not a terminal (a log), each run of a flutter search prints a line as it ends
    (a unit of an hour says something before its end); the runs' lines count the unit's runs."""
    import json as _json

    res = tmp_path / "res"
    assert main(["sweep", "--case", "typical-section", "--solver", "theodorsen", "--tables", "convergence",
                 "--schemes", "hlm2", "--n-per-period", "40", "--executor", "serial", "--results", str(res),
                 "--no-report"]) == ExitCode.OK
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if "flutter hlm2 N=40: run at V* = " in x]
    unit = _json.loads(next(res.rglob("flutter/*.json")).read_text())
    assert len(lines) == unit["result"]["n_runs"] >= 3
    assert f"{unit['result']['runs'][0]['vstar']:.6g}" in lines[0]
