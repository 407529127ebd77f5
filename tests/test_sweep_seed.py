"""``seed = "coarser"``: each scheme's flutter search at an N starts from its roots at the coarser N."""

import statistics

import pytest

from benchsuite.api import BenchsuiteError
from benchsuite.executors import SerialExecutor
from benchsuite.plugins import default_registry
from benchsuite.simulate import resolve_case
from benchsuite.store import ResultsStore
from benchsuite.sweep import Planner, make_plan, run_sweep
from benchsuite.sweep.estimate import plan_sweep
from helpers import stopping_at

CASE = "typical-section"
NS = [16, 32, 64]


def plan(case=CASE, **over):
    kw = dict(schemes=["ca-rk"], n_per_period=NS, tables="convergence", periods=6.0)
    kw.update(over)
    return make_plan(resolve_case(case), "theodorsen", kw.pop("schemes"), kw.pop("n_per_period"), **kw)


def test_the_seed_is_the_coarser_root_s_error_shrunk_by_the_scheme_s_order():
    """By hand, from the AGARD sweep's numbers: start 0.3846 and CA-R-K's root 0.334408 at N = 50 put
    its N = 100 search at 0.3846 - 0.050192 / 2 = 0.359504 (first order); a second-order scheme at
    0.3846 - 0.050192 / 4 = 0.372052, a fourth-order one at 0.3846 - 0.050192 / 16 = 0.381463."""
    pl = Planner(plan(schemes=["ca-rk", "hlm2", "hlm4"], seed="coarser", search_start=0.3846), default_registry())
    assert pl.seed("ca-rk", (50, 0.334408), 100) == pytest.approx(0.359504, abs=1e-12)
    assert pl.seed("hlm2", (50, 0.334408), 100) == pytest.approx(0.372052, abs=1e-12)
    assert pl.seed("hlm4", (50, 0.334408), 100) == pytest.approx(0.381463, abs=1e-12)
    assert pl.seed("ca-rk", None, 100) == 0.3846                 # no root at the coarser N: the start


def test_bad_seed_is_refused():
    with pytest.raises(BenchsuiteError, match="--seed"):
        plan(seed="nearest")
    assert "seed" not in plan() and "seed" not in plan(seed="start")   # the default plan as before


def test_seeded_searches_start_near_their_roots_and_find_the_same_ones(tmp_path):
    """CA-R-K on the Isogai section with the linear model converges at first order from below (1.72,
    2.06, 2.24 at N = 10, 20, 40 against 2.387): seeded, each finer search starts where its coarser
    root and the order put it, finds the same root, and the sweep takes fewer runs (22 against 30
    when this was written)."""
    ns = [10, 20, 40]
    isogai = dict(case="isogai-a", n_per_period=ns)
    plain = run_sweep(plan(**isogai), ResultsStore(tmp_path / "plain"), SerialExecutor()).analysis
    store = ResultsStore(tmp_path / "seeded")
    seeded = run_sweep(plan(seed="coarser", **isogai), store, SerialExecutor()).analysis
    roots = {n: plain.flutter[("ca-rk", n)][1].result["flutter_speed_index"] for n in ns}
    v0 = plain.vstar0
    assert roots[10] < roots[20] < roots[40] < v0                  # first order, from below
    starts = [seeded.flutter[("ca-rk", n)][0]["vstar_guess"] for n in ns]
    assert starts == [v0, round(v0 + (roots[10] - v0) / 2, 6), round(v0 + (roots[20] - v0) / 2, 6)]
    xtol = plan()["search"]["xtol"]
    for n in ns:
        got = seeded.flutter[("ca-rk", n)][1].result["flutter_speed_index"]
        assert got == pytest.approx(roots[n], abs=xtol * v0)
    runs = {name: sum(len(an.flutter[("ca-rk", n)][1].result["runs"]) for n in ns)
            for name, an in (("plain", plain), ("seeded", seeded))}
    assert runs["seeded"] < runs["plain"], runs
    # the same command again: every unit found (as a report finds them), nothing computed
    again = run_sweep(plan(seed="coarser", **isogai), store, SerialExecutor())
    assert again.computed == 0 and again.analysis.complete
    assert plan_sweep(plan(seed="coarser", **isogai), store).needed == []


def test_a_search_stored_or_begun_from_the_start_is_kept(tmp_path):
    """Units of the unseeded plan already in the store are reused as they are; a finer N waits for
    its coarser one in the plan (its start comes from that root), and the estimate counts it."""
    store = ResultsStore(tmp_path)
    run_sweep(plan(n_per_period=NS[:2]), store, SerialExecutor())
    out = run_sweep(plan(n_per_period=NS[:2], seed="coarser"), store, SerialExecutor())
    assert out.computed == 0 and out.analysis.flutter[("ca-rk", 32)][0]["vstar_guess"] == out.analysis.vstar0
    fresh = plan_sweep(plan(seed="coarser"), ResultsStore(tmp_path / "new"))
    assert len(fresh.needed) == 1 and len(fresh.later) == 2
    assert fresh.needed[0]["n_per_period"] == 16 and "plan: 1 units to compute now" in fresh.text()
    assert "then 2 flutter searches seeded" in fresh.text()


def test_a_search_begun_from_the_start_goes_on_from_there(tmp_path, monkeypatch):
    """A finer N's search with runs stored from the plan's start (an unseeded call stopped part way)
    goes on from them under ``seed = "coarser"``, not from a new start that would waste them."""
    import benchsuite.flutter as fl
    from benchsuite.sweep import units
    from benchsuite.sweep.plan import flutter_config

    store = ResultsStore(tmp_path)
    run_sweep(plan(n_per_period=NS[:1]), store, SerialExecutor())
    cfg0 = flutter_config(plan(), "ca-rk", NS[1], Planner(plan()).vstar0)
    real = fl.simulate
    monkeypatch.setattr(fl, "simulate", stopping_at(2, real))
    assert units.execute_unit(cfg0, runs=str(tmp_path)).get("failed")
    monkeypatch.setattr(fl, "simulate", real)
    out = run_sweep(plan(n_per_period=NS[:2], seed="coarser"), store, SerialExecutor())
    cfg, rec = out.analysis.flutter[("ca-rk", NS[1])]
    assert cfg == cfg0 and rec.result["runs"][0]["vstar"] == cfg0["vstar_guess"]


def test_a_piece_counts_its_seeded_searches_as_planned(tmp_path):
    """The plan holds a search it seeds later under its scheme and N (its key is not known before its
    coarser root is); the piece's account matches the search it then ran to that estimate."""
    from benchsuite.sweep.estimate import later_key
    from benchsuite.sweep.pieces import piece_account

    store = ResultsStore(tmp_path)
    planned = plan_sweep(plan(seed="coarser"), store)
    assert {later_key(c) for c in planned.later} <= set(planned.per_unit) and len(planned.per_unit) == len(NS)
    outcome = run_sweep(plan(seed="coarser"), store, SerialExecutor())
    account = piece_account(planned, outcome, "benchsuite sweep ...", 1)
    assert outcome.computed == len(NS) and account["planned_units"] == len(NS)
    assert account["unplanned"] == 0


def test_the_cli_seeds_and_the_report_says_where_each_search_started(tmp_path, capsys):
    from benchsuite.cli import main

    args = ["sweep", "--case", "isogai-a", "--solver", "theodorsen", "--schemes", "ca-rk", "--n-per-period", "10,20",
            "--periods", "6", "--tables", "convergence", "--seed", "coarser", "--executor", "serial",
            "--results", str(tmp_path / "results"), "--reports", str(tmp_path / "reports")]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "plan: 1 units to compute now (1 flutter), then 1 flutter searches seeded" in err
    text = (tmp_path / "reports" / "isogai-a" / "theodorsen" / "report.md").read_text()
    assert "--seed coarser" in text
    assert "seeded from the scheme's root at the coarser N" in text and "ca-rk at N = 20 from 2.05406" in text
    assert main([*args, "--stored-only"]) == 0
    assert "stored only: 2 units stored, 0 missing" in capsys.readouterr().err


def test_a_report_of_a_seeded_sweep_part_way_lists_the_searches_it_holds_for_later(tmp_path):
    from benchsuite.report.data import collect

    store = ResultsStore(tmp_path)
    out = run_sweep(plan(seed="coarser"), store, SerialExecutor(), compute=False)
    assert collect(out.analysis, store=store).missing == [f"flutter ca-rk N={n}" for n in NS]


def _units(an):
    """Each (scheme, N): its start and its record's status (None: missing)."""
    return {k: (cfg["vstar_guess"], None if rec is None else rec.result.get("status"))
            for k, (cfg, rec) in an.flutter.items()}


def _report_units(tmp_path, p, store):
    """The unit set the report and ``--stored-only`` read from the same store."""
    from benchsuite.report.data import load
    from benchsuite.sweep import write_manifest

    stored = run_sweep(p, store, SerialExecutor(), compute=False)
    write_manifest(store, stored, "test")
    return _units(stored.analysis), _units(load(store.root, p["case"]["name"], "theodorsen").analysis)


def test_the_sweep_and_its_report_agree_on_the_units_around_a_failed_start(tmp_path):
    """A failed unit from the plan's start is not kept: the seeded sweep computes the seeded unit, and
    ``--stored-only`` and the report find that one (not the failure, and nothing missing)."""
    from benchsuite.sweep.plan import flutter_config

    store = ResultsStore(tmp_path)
    p = plan(seed="coarser")
    run_sweep(plan(n_per_period=NS[:1]), store, SerialExecutor())
    store.save(flutter_config(p, "ca-rk", NS[1], Planner(p).vstar0), {"status": "failed", "error": "x"})
    out = run_sweep(p, store, SerialExecutor())
    assert out.computed == 2 and out.analysis.complete
    swept = _units(out.analysis)
    assert swept[("ca-rk", NS[1])][0] != out.analysis.vstar0
    assert all(status == "ok" for _, status in swept.values())
    assert _report_units(tmp_path, p, store) == (swept, swept)


def test_force_recomputes_the_units_it_keeps_and_the_report_finds_them(tmp_path):
    """``--force`` on a store of unseeded units without their runs (as Dask stores them): the same
    units are recomputed (from the start), so the report finds every one of them."""
    import shutil

    store = ResultsStore(tmp_path)
    run_sweep(plan(), store, SerialExecutor())
    shutil.rmtree(store.directory(CASE, "theodorsen") / "flutter-run")
    out = run_sweep(plan(seed="coarser"), store, SerialExecutor(), force=True)
    assert out.computed == len(NS) and out.analysis.complete
    assert {v for v, _ in _units(out.analysis).values()} == {out.analysis.vstar0}
    assert _report_units(tmp_path, plan(seed="coarser"), store) == (_units(out.analysis),) * 2


def test_stored_finer_units_show_while_a_coarser_one_is_pending(tmp_path):
    """With the coarsest N's record gone, the finer units stored from the start are still the
    report's (kept), not held for later; only the coarsest is missing."""
    store = ResultsStore(tmp_path)
    run_sweep(plan(), store, SerialExecutor())
    from benchsuite.sweep.plan import flutter_config

    p = plan(seed="coarser")
    store.load(flutter_config(p, "ca-rk", NS[0], Planner(p).vstar0)).path.unlink()
    an = run_sweep(p, store, SerialExecutor(), compute=False).analysis
    assert an.later == [] and [c["n_per_period"] for c in an.needed] == [NS[0]]
    assert all(rec is not None for (s, n), (_, rec) in an.flutter.items() if n != NS[0])


def test_the_plan_counts_a_seeded_search_s_runs_from_how_far_the_seed_rule_has_missed(tmp_path):
    """A seeded search starts at the seed rule's prediction of its root, so the plan counts its runs
    from how far that rule has missed the stored roots, not from the distance to the coarser root (the
    AGARD sweep's CA-R-K at N = 100, seeded 0.1 % from its root but 7.5 % from N = 50's, was planned at
    7 runs, took 3: 0.29 of the plan).  The miss by hand from the stored roots at N = 10 and 20."""
    from benchsuite.sweep.estimate import _unit_seconds, _whole_run_solves, seed_error, stored_costs
    from benchsuite.sweep.planner import kept_searches

    store = ResultsStore(tmp_path)
    isogai = dict(case="isogai-a", seed="coarser")
    run_sweep(plan(n_per_period=[10, 20], **isogai), store, SerialExecutor())
    p = plan(n_per_period=[10, 20, 40], **isogai)
    reg = default_registry()
    pl = Planner(p, reg)
    an = pl.analyse(store.load, kept_searches(store, p))
    r10, r20 = (an.flutter[("ca-rk", n)][1].result["flutter_speed_index"] for n in (10, 20))
    v0 = pl.vstar0
    miss = abs(round(v0 + (r10 - v0) / 2, 6) - r20) / r20          # first order: half the error at 10
    assert seed_error(pl, an) == pytest.approx(miss, rel=1e-12)
    (cfg,) = an.needed
    assert cfg["vstar_guess"] == round(v0 + (r20 - v0) / 2, 6)
    costs = stored_costs(store, p["case"]["name"], "theodorsen", p["solver"]["settings"])
    costs.seed_error = miss
    near = [runs for d, runs in costs.searches if 1 / 3 <= d / miss <= 3]      # within a factor of 3
    assert near and costs.expected_runs(cfg, seeded=True) == statistics.median(near)
    out = plan_sweep(p, store, reg)
    whole = _whole_run_solves(cfg, reg)
    assert out.per_unit[pl.key_of(cfg)] == pytest.approx(costs.expected_runs(cfg, True) * whole *
                                                          costs.seconds_a_solve(40))
    # the distance to the coarser root would have planned another count
    assert costs.expected_runs(cfg) != costs.expected_runs(cfg, seeded=True)
    assert _unit_seconds(cfg, costs, None, reg) != out.per_unit[pl.key_of(cfg)]
    # a search held for later (N = 80 waits for N = 40's root) is planned the same way, and said so
    later = plan_sweep(plan(n_per_period=[10, 20, 40, 80], **isogai), store, reg)
    assert len(later.later) == 1 and later.seed_error == pytest.approx(miss, rel=1e-12)
    assert f"start {miss:.1e} from their roots, the seed rule's median miss so far" in later.text()
