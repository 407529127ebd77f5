"""Reports: regenerated from stored results only, with their provenance; incomplete stores are said so."""

import json

import pytest

from benchsuite import flutter, report, sweep
from benchsuite.report import estimates, figures
from benchsuite.sweep import execution
from benchsuite.cli import main
from benchsuite.executors import SerialExecutor
from benchsuite.simulate import resolve_case
from benchsuite.store import ResultsStore

CASE = "typical-section"


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    root = tmp_path_factory.mktemp("store")
    plan = sweep.make_plan(resolve_case(CASE), "theodorsen", ["hlm2", "ealm4"], [20, 40], periods=6.0,
                           stability={"periods": 4.0})
    out = sweep.run_sweep(plan, ResultsStore(root / "results"), SerialExecutor())
    sweep.write_manifest(ResultsStore(root / "results"), out, "benchsuite sweep (test)")
    return root, out


def _no_compute(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("a report must not compute")

    monkeypatch.setattr(execution, "execute_unit", refuse)   # where run_sweep looks it up
    monkeypatch.setattr(flutter, "flutter_search", refuse)
    monkeypatch.setattr(flutter, "simulate", refuse)


def test_report_from_stored_results_only(stored, tmp_path, monkeypatch, capsys):
    root, out = stored
    _no_compute(monkeypatch)
    rc = main(["report", "--case", CASE, "--results", str(root / "results"), "--reports", str(tmp_path)])
    assert rc == 0
    d = tmp_path / CASE / "theodorsen"
    names = {p.name for p in d.iterdir()}
    assert {"report.md", "convergence.csv", "stability.csv", "stability_runs.csv", "cost.csv", "responses.png",
            "unstable.png", "accuracy_cost.png", "convergence.png"} <= names
    md = (d / "report.md").read_text()
    assert "Produced by: `benchsuite report" in md
    for what in ("Git commit:", "Date:", "cores", "Machine:", "Stability and accuracy limits", "Table 1", "Table 2"):
        assert what in md
    _, rec = out.analysis.flutter[("hlm2", 40)]                 # each unit's runs and wall time, from its record
    runs = rec.result["runs"]
    wall, cpu = sum(r["wall_time_s"] for r in runs), sum(r["cpu_time_s"] for r in runs)
    cell = f"{len(runs)} runs, {wall:,.0f} s (CPU/wall {cpu / wall:.2f})"
    assert any(line.startswith("| hlm2 |") and line.rstrip().endswith(f"| {cell} |") for line in md.splitlines())
    import pandas as pd

    conv = pd.read_csv(d / "convergence.csv")
    assert set(conv["scheme"]) == {"hlm2", "ealm4"} and set(conv["n_per_period"]) == {20, 40}
    expect = {k: rec.result["flutter_speed_index"] for k, (cfg, rec) in out.analysis.flutter.items()}
    for _, row in conv.iterrows():
        if row["status"] == "ok":
            assert row["flutter_speed_index"] == expect[(row["scheme"], row["n_per_period"])]
    stab = pd.read_csv(d / "stability.csv")
    limits = {s: ss.scan.limit for s, ss in out.analysis.stability.items()}
    assert dict(zip(stab["scheme"], stab["stability_limit"])) == limits
    assert "flutter speed index" in capsys.readouterr().out


def test_the_report_names_the_mode_that_grows_below_the_stability_limit(stored, tmp_path, monkeypatch):
    """Every run of the stability scan is a row of stability_runs.csv (``scan`` stability), and where
    one grows or diverged, the mode that grows: against the one-step map of HLM2 on the linear model
    (its eigenvalue of largest modulus, found without the runs), the run at N = 4 that diverged turns
    at its angle a step, pi / dt, and grows by its modulus a step; the table names the mode just
    below the limit (HLM2 on typical-section: N = 7, the eigenvalue -1.064, in alpha)."""
    import numpy as np
    import pandas as pd

    from benchsuite.linear_stability import one_step_map
    from benchsuite.simulate import make_solver, time_step

    root, out = stored
    _no_compute(monkeypatch)
    assert main(["report", "--case", CASE, "--results", str(root / "results"), "--reports", str(tmp_path)]) == 0
    d = tmp_path / CASE / "theodorsen"
    runs = pd.read_csv(d / "stability_runs.csv")
    for scheme, ss in out.analysis.stability.items():
        mine = runs[(runs["scan"] == "stability") & (runs["scheme"] == scheme)]
        assert sorted(mine["n_per_period"]) == sorted(n for n, *_ in ss.bounded_trail)
    case = resolve_case(CASE)
    flow = make_solver(case, "theodorsen")
    v = out.analysis.conditions[0][1]
    from benchsuite.plugins import default_registry

    for n in (4, 7):
        lam = one_step_map(case, flow, default_registry().scheme("hlm2"), n, v).eigenvalues
        lam = lam[np.argmax(np.abs(lam))]
        row = runs[(runs["scan"] == "stability") & (runs["scheme"] == "hlm2") & (runs["n_per_period"] == n)].iloc[0]
        assert row["growing_frequency"] == pytest.approx(abs(np.angle(lam)) / time_step(case, flow, n), rel=1e-4)
        assert row["growth_per_step"] == pytest.approx(abs(lam), rel=2e-3)
        assert bool(row["nyquist"]) and row["growing_coordinate"] == "alpha"
    assert runs[(runs["scheme"] == "hlm2") & (runs["n_per_period"] == 4)].iloc[0]["status"] == "diverged"
    md = (d / "report.md").read_text()
    # the highest structural mode's steps a period at the limit, N omega_f / omega_max, by hand from the
    # structure's in-vacuo frequencies
    from benchsuite.structure import structure_from_case

    w_max = max(structure_from_case(case).natural_frequencies())
    cell = f"{8 * flow.reference_flutter(case, case.mach)[1] / w_max:.3g}"
    assert f"| hlm2 | 8 (N = 7: ω = π/Δt, in alpha, nearest mode 2) | {cell} |" in md
    assert one_step_map(case, flow, default_registry().scheme("hlm2"), 8, v).spectral_radius < 1.0   # the 8


def test_the_header_counts_each_stored_unit_once(stored, tmp_path, monkeypatch):
    """Every flutter search and stability run of the sweep, the stability scan's too (here with the
    accuracy scan pending) and a run both scans asked for once: the store's files of those kinds."""
    import re

    import shutil

    root, out = stored
    _no_compute(monkeypatch)
    results = tmp_path / "results"
    shutil.copytree(root / "results", results)
    folder = results / CASE / "theodorsen"
    v_f = out.analysis.conditions[1][1]
    last = out.analysis.stability["hlm2"].bounded_trail[-1][4]   # and hlm2's stability scan: its last run
    for path in (folder / "stability").glob("*.json"):       # the accuracy scan left pending: no V_f run
        if json.loads(path.read_text())["config"]["vstar"] == v_f or path.stem == last.key:
            path.unlink()
            path.with_suffix(".npz").unlink(missing_ok=True)
    rc = main(["report", "--case", CASE, "--results", str(results), "--reports", str(tmp_path / "rep")])
    assert rc == 1                                          # incomplete
    import numpy as np
    import pandas as pd

    stab = pd.read_csv(tmp_path / "rep" / CASE / "theodorsen" / "stability.csv").set_index("scheme")
    assert stab.loc["hlm2", "stability_status"] == "pending"            # no claim from it while pending
    assert stab.loc["hlm2", "stability_limit"] == stab.loc["hlm2", "stability_limit"]   # though one so far
    assert np.isnan(stab.loc["hlm2", "highest_mode_samples_at_limit"])
    md = (tmp_path / "rep" / CASE / "theodorsen" / "report.md").read_text()
    files = len(list((folder / "flutter").glob("*.json"))) + len(list((folder / "stability").glob("*.json")))
    assert int(re.search(r"- Results: (\d+) stored units", md).group(1)) == files


def test_the_no_compute_guard_is_where_the_sweep_looks(tmp_path, monkeypatch):
    """The guard above patches the name the sweep calls: a sweep under it computes nothing.  Stability
    units only (theodorsen's exact reference needs no flutter search), so that the patched
    ``flutter.simulate`` cannot be what stops it."""
    _no_compute(monkeypatch)
    plan = sweep.make_plan(resolve_case(CASE), "theodorsen", ["hlm2"], [20], tables="stability",
                           stability={"periods": 4.0})
    out = sweep.run_sweep(plan, ResultsStore(tmp_path / "results"), SerialExecutor())
    assert out.computed == 0 and out.failures
    assert all("a report must not compute" in err for _, err in out.failures.values())


def test_published_limits_are_printed_beside_the_measured_ones(stored, tmp_path):
    import dataclasses

    root, out = stored
    plan = {**out.analysis.plan, "published": {"source": "a paper", "stability_limits": {"hlm2": "about 30"}}}
    data = report.collect(dataclasses.replace(out.analysis, plan=plan))
    report.write_reports(data, tmp_path)
    md = (tmp_path / CASE / "theodorsen" / "report.md").read_text()
    assert ("| scheme | stability limit (growing mode just below) | highest mode's steps a period there | "
            "accuracy limit | just below | why it fails accuracy just below | published |") in md
    section = md.split("## Stability and accuracy limits")[1].split("\n## ")[0]
    rows = {line.split("|")[1].strip(): line.split("|")[-2].strip() for line in section.splitlines()
            if line.startswith("| hlm2 ") or line.startswith("| ealm4 ")}
    assert rows == {"hlm2": "about 30", "ealm4": "—"}
    assert "as a paper states it" in md
    # where the limits come from another source than the table's, and statements the header prints
    plan = {**plan, "published": {**plan["published"], "stability_source": "its Fig. 11", "notes": ["dt is N = 26"]}}
    report.write_reports(report.collect(dataclasses.replace(out.analysis, plan=plan)), tmp_path)
    md = (tmp_path / CASE / "theodorsen" / "report.md").read_text()
    assert "as its Fig. 11 states it" in md and "- Published: dt is N = 26" in md.split("## ")[0]


def test_against_a_case_file_reference_the_report_adds_the_solvers_own_convergence(stored, tmp_path):
    import dataclasses

    import numpy as np

    root, out = stored
    an = out.analysis
    plain = report.convergence_rows(report.collect(an))
    assert all("error_vs_converged" not in r for r in plain)           # exact reference: nothing to add
    data = report.collect(dataclasses.replace(an, reference={**an.reference, "kind": "case"}))
    own, who, how = report.self_converged(data)
    # two N: no extrapolation; each scheme's estimate is its root at N = 40, uncertain by its change from N = 20
    v = {(s, n): rec.result["flutter_speed_index"] for (s, n), (cfg, rec) in an.flutter.items()}
    u = {s: abs(v[(s, 40)] - v[(s, 20)]) for s in ("hlm2", "ealm4")}
    expect = sorted(s for s in u if u[s] <= 10.0 * min(u.values()))
    expect = expect if len(expect) > 1 else ["ealm4", "hlm2"]   # one finest root alone is not a reference
    assert how == "estimates" and sorted(who) == expect
    assert own == pytest.approx(float(np.median([v[(s, 40)] for s in expect])))
    for r in report.convergence_rows(data):
        assert r["error_vs_converged"] == pytest.approx(r["flutter_speed_index"] / own - 1.0)
    report.write_reports(data, tmp_path)
    md = (tmp_path / CASE / "theodorsen" / "report.md").read_text()
    assert f"this solver's own V\\*_f = {own:.6g}" in md


def test_report_json(stored, tmp_path, monkeypatch, capsys):
    root, _ = stored
    _no_compute(monkeypatch)
    assert main(["report", "--case", CASE, "--results", str(root / "results"), "--reports", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert "exact" in doc["reference"]["source"] and doc["missing"] == [] and doc["corrupt"] == []
    assert {r["scheme"] for r in doc["tables"]["stability"]} == {"hlm2", "ealm4"}


def test_report_says_when_results_are_corrupt_or_missing(stored, tmp_path, monkeypatch, capsys):
    import shutil

    root, out = stored
    copy = tmp_path / "results"
    shutil.copytree(root / "results", copy)
    cfg, rec = out.analysis.flutter[("hlm2", 40)]
    bad = copy / rec.path.relative_to(root / "results")
    bad.write_text(bad.read_text()[:50])
    _no_compute(monkeypatch)
    rc = main(["report", "--case", CASE, "--results", str(copy), "--reports", str(tmp_path / "rep")])
    assert rc == 1
    err = capsys.readouterr().err
    assert "corrupt, not used" in err and str(bad) in err
    data = report.load(copy, CASE, "theodorsen")
    row = next(r for r in report.convergence_rows(data) if r["scheme"] == "hlm2" and r["n_per_period"] == 40)
    assert row["status"] == "missing" and row["flutter_speed_index"] is None
    assert "Incomplete" in (tmp_path / "rep" / CASE / "theodorsen" / "report.md").read_text()


def test_a_search_part_way_shows_its_runs_so_far_and_its_bracket(stored, tmp_path, monkeypatch):
    """A flutter unit not stored yet whose search has stored runs (a sweep stopped mid-search, or one
    another process is running) is missing, with its runs so far and the bracket they make: the highest
    decaying and the lowest growing speed, which hold the root the finished search found."""
    import shutil

    root, out = stored
    copy = tmp_path / "results"
    shutil.copytree(root / "results", copy)
    cfg, rec = out.analysis.flutter[("hlm2", 40)]
    runs = rec.result["runs"]
    (copy / rec.path.relative_to(root / "results")).unlink()          # the unit goes; its runs stay
    _no_compute(monkeypatch)
    data = report.load(copy, CASE, "theodorsen")
    assert len(data.partial[("hlm2", 40)]) == len(runs) >= 3 and ("ealm4", 40) not in data.partial
    row = next(r for r in report.convergence_rows(data) if r["scheme"] == "hlm2" and r["n_per_period"] == 40)
    lo = max(r["vstar"] for r in runs if r["growth_rate"] < 0)
    hi = min(r["vstar"] for r in runs if r["growth_rate"] > 0 and r["vstar"] > lo)
    assert row["status"] == "missing" and row["search_runs"] == len(runs)
    assert (row["bracket_low"], row["bracket_high"]) == (lo, hi) and lo < rec.result["flutter_speed_index"] < hi
    assert row["search_wall_time_s"] == pytest.approx(sum(r["wall_time_s"] for r in runs))
    report.write_reports(data, tmp_path / "rep")
    md = (tmp_path / "rep" / CASE / "theodorsen" / "report.md").read_text()
    assert f"missing ({len(runs)} runs stored)" in md and f"root in [{lo:.6g}, {hi:.6g}]" in md
    assert "1 of them flutter searches part way" in md


def test_report_without_a_sweep_is_a_usage_error(tmp_path, capsys):
    assert main(["report", "--case", CASE, "--results", str(tmp_path / "none")]) == 2
    assert "run `benchsuite sweep" in capsys.readouterr().err


def test_observed_order_uses_the_fine_end_of_one_sign():
    rows = [{"scheme": "s", "n_per_period": n, "relative_error": e, "below_stability_limit": False}
            for n, e in [(10, -1e-2), (20, 4e-3), (40, 1e-3), (80, 2.5e-4), (160, 1e-12)]]
    rows.append({"scheme": "t", "n_per_period": 40, "relative_error": 1e-3, "below_stability_limit": False})
    orders = report.observed_orders(rows, xtol=1e-8)
    assert orders["s"] == pytest.approx(2.0, abs=1e-9)
    assert orders["t"] is None                                 # one point is not an order


def test_symlog_ticks_leave_the_linear_band_to_zero():
    """A diverged run's symmetric-log axis: 0 and whole decades beyond the linear band, so that the
    labels of the decades inside the band (which crowded 0 in the stability figure) are gone."""
    ticks = figures._symlog_ticks(5e-3, 0.12)
    assert ticks == [-0.1, -0.01, 0.0, 0.01, 0.1]
    assert figures._symlog_ticks(0.5, 0.6) == [-0.5, 0.0, 0.5]  # no decade beyond the band
    many = figures._symlog_ticks(1e-6, 1e20)
    assert len(many) <= 11 and 0.0 in many and all(abs(t) >= 1e-5 for t in many if t)


def test_difference_order_recovers_the_order_and_the_limit_without_a_reference():
    """phi(N) = 1 + C / N^p: three N recover p and phi = 1 (Celik et al. 2008), with equal and with
    unequal refinement ratios; oscillating, diverging or unresolved differences give no order."""
    cases = [(2.0, [40, 80, 160]), (4.0, [40, 80, 160]), (2.0, [40, 75, 200]), (1.0, [30, 45, 100]),
             # r32 > r21^2, where Celik's fixed-point iteration diverges (it overflowed here), and the
             # paper's own N = 40, 75, 100
             (2.0, [40, 80, 100]), (2.0, [20, 40, 50]), (1.0, [75, 100, 150]), (6.0, [40, 75, 100]),
             (4.0, [40, 75, 100])]
    for p, ns in cases:
        vs = [1.0 + 3.0 * (ns[0] / n) ** p for n in ns]
        got, ext = report.difference_order(ns, vs)
        assert got == pytest.approx(p, rel=1e-8) and ext == pytest.approx(1.0, abs=1e-12)
    assert report.difference_order([40, 80, 160], [1.01, 0.99, 1.001]) == (None, None)
    assert report.difference_order([40, 80, 160], [1.0, 1.01, 1.03]) == (None, None)  # diverging
    assert report.difference_order([40, 80, 160], [1.0, 1.0, 1.0 + 1e-12], tol=1e-9) == (None, None)
    assert report.difference_order([40, 80], [1.0, 1.1]) == (None, None)


def test_converged_estimates_extrapolate_where_an_order_holds_else_take_the_finest_root():
    """A scheme's own converged estimate: the Richardson extrapolation where its three finest roots converge
    at an observed order 1-8 (uncertain by the extrapolation's distance from the finest root), else its
    finest root, uncertain by the change of its two finest roots (a converged sequence with noise of
    no sign, a sub-first-order one, one with two roots); roots below the stability limit do not count."""
    def rows(scheme, pts, below=()):
        return [{"scheme": scheme, "n_per_period": n, "flutter_speed_index": v, "below_stability_limit": n in below}
                for n, v in pts]

    ns = [40, 80, 160]
    r = (rows("p2", [(n, 1.0 + 3e-3 * (40 / n) ** 2) for n in ns])
         + rows("conv", [(40, 1.0005), (80, 0.999998), (160, 0.999999)])
         + rows("slow", [(n, 1.0 + 0.1 * (40 / n) ** 0.7) for n in ns])
         + rows("two", [(80, 1.01), (160, 1.001)])
         + rows("one", [(20, 5.0), (40, 1.2), (160, 1.0)], below=(20, 40)))
    est = report.converged_estimates(r, xtol=1e-8)
    assert set(est) == {"p2", "conv", "slow", "two"}                   # one root above the limit: none
    v, u, kind = est["p2"]
    assert kind == "extrapolated" and v == pytest.approx(1.0, abs=1e-12) and u == pytest.approx(3e-3 / 16)
    assert est["conv"] == (0.999999, pytest.approx(1e-6), "finest")
    assert est["slow"][2] == "finest" and est["slow"][1] == pytest.approx(0.1 * (0.25**0.7 - 0.5**0.7) * -1)
    assert est["two"] == (1.001, pytest.approx(9e-3), "finest")
    same = rows("flat", [(40, 1.1), (80, 1.0), (160, 1.0)])
    assert report.converged_estimates(same, xtol=1e-8)["flat"][1] == pytest.approx(2e-9)  # floored at the resolution


def test_the_own_converged_value_is_the_median_of_the_most_certain_estimates(stored, monkeypatch):
    """Estimates within 10 x the smallest uncertainty make the solver's own converged value (so two
    converged fourth-order schemes outweigh second-order extrapolations 1e-4 away); the rest do not."""
    import dataclasses

    root, out = stored
    an = out.analysis
    data = report.collect(dataclasses.replace(an, reference={**an.reference, "kind": "case"}))
    monkeypatch.setattr(estimates, "converged_estimates", lambda rows, xtol: {
        "a": (2.40, 1e-3, "extrapolated"), "b": (2.42, 5e-3, "finest"), "c": (9.0, 2e-2, "finest")})
    own, who, how = report.self_converged(data)
    assert (own, who, how) == (pytest.approx(2.41), ["a", "b"], "estimates")
    alone = {"a": (2.40, 1e-6, "finest"), "b": (2.42, 5e-3, "finest"), "c": (9.0, 2e-2, "finest")}
    monkeypatch.setattr(estimates, "converged_estimates", lambda rows, xtol: alone)
    assert report.self_converged(data) == (pytest.approx(2.41), ["a", "b"], "estimates")   # two, not a alone
    monkeypatch.setattr(estimates, "converged_estimates", lambda rows, xtol: {"a": alone["a"]})
    assert report.self_converged(data) == (None, [], "")                                   # nothing to set it by
    monkeypatch.setattr(estimates, "converged_estimates", lambda rows, xtol: {"a": (2.40, 1e-6, "extrapolated")})
    assert report.self_converged(data)[:2] == (pytest.approx(2.40), ["a"])                 # an extrapolation may
    # the own value's uncertainty: the largest of its estimates', relative, floored at the search's resolution
    monkeypatch.setattr(estimates, "converged_estimates", lambda rows, xtol: {
        "a": (2.40, 1e-3, "extrapolated"), "b": (2.42, 5e-3, "finest"), "c": (9.0, 2e-2, "finest")})
    assert report.own_uncertainty(data, []) == pytest.approx(5e-3 / 2.41)
    monkeypatch.setattr(estimates, "converged_estimates", lambda rows, xtol: {"a": (2.40, 0.0, "extrapolated")})
    assert report.own_uncertainty(data, []) == pytest.approx(report.resolution(data.plan["search"]["xtol"]))


def test_orders_are_fitted_only_where_the_error_is_asymptotic():
    """Made-up errors: a clean fourth-order series gives 4.00; one whose error changes sign at the fine
    end (IALM2 on typical-section between N = 200 and 600) fits only its same-sign, shrinking part, and
    where that is pre-asymptotic (local orders 5.3 and 3.1, as IALM4's) says so; errors within ten
    times the resolution (1e-8 * 0.2) are left out."""
    from benchsuite.report.estimates import observed_orders, order_text, orders_asymptotic

    def rows(scheme, pairs):
        return [{"scheme": scheme, "n_per_period": n, "relative_error": e, "below_stability_limit": False}
                for n, e in pairs]

    clean = rows("clean", [(n, 3.0 * n**-4.0) for n in (10, 20, 40, 80)])
    flips = rows("flips", [(40, 2e-3), (100, 3e-4), (200, 4e-5), (600, -2e-6), (1800, -2.5e-7)])
    pre = rows("pre", [(40, 1e-2), (80, 1e-2 / 2**5.3), (160, 1e-2 / 2**5.3 / 2**3.1)])
    tiny = rows("tiny", [(40, 1e-6), (80, 1e-7), (160, 1.5e-8), (320, 1e-9)])
    all_rows = clean + flips + pre + tiny
    orders, asym = observed_orders(all_rows, 1e-8), orders_asymptotic(all_rows, 1e-8)
    assert orders["clean"] == pytest.approx(4.0) and asym["clean"] is True
    assert orders["flips"] is None            # two of one sign at the fine end: no three-point fit
    assert asym["pre"] is False and order_text(orders["pre"], asym["pre"]).endswith("(pre-asymptotic)")
    assert orders["tiny"] is None             # 1e-9 is below ten times the resolution
    # a consistent fit above the declared order (IALM4's 5.05 from N = 40-100) is not the asymptotic one
    above = rows("above", [(40, 1.4e-5), (75, 6.0e-7), (100, 1.4e-7)])
    assert orders_asymptotic(above, 1e-8)["above"] is True
    assert orders_asymptotic(above, 1e-8, {"above": 4})["above"] is False


@pytest.mark.parametrize("case, solver, results, reports", [
    ("isogai-a", "euler2d", "reports/isogai-a/euler2d/units", "reports"),             # Table 1 on euler2d
    ("isogai-a", "euler2d", "reports/pseudo-tol/bdf2/isogai-a/euler2d/units", "reports/pseudo-tol/bdf2"),
    ("isogai-a", "euler2d", "reports/pseudo-tol/bdf3/isogai-a/euler2d/units", "reports/pseudo-tol/bdf3"),
    ("isogai-a", "euler2d", "reports/pseudo-tol/0.1/isogai-a/euler2d/units", "reports/pseudo-tol/0.1"),
    ("agard445.6", "euler3d", "reports/agard445.6/euler3d/units", "reports"),       # the 3D sweep, as far as it ran
])
def test_a_committed_euler_sweep_report_rebuilds_from_its_committed_units(case, solver, results, reports, tmp_path,
                                                                          monkeypatch):
    """Issue 20, item 6, for the sweep reports: ``benchsuite report`` on a checkout's committed units
    rebuilds the committed flutter speeds (and verdicts) digit for digit, computing nothing."""
    import csv
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    _no_compute(monkeypatch)
    rc = main(["report", "--case", case, "--solver", solver, "--results", str(root / results),
               "--reports", str(tmp_path), "--json"])
    def speeds(path):
        return {(r["scheme"], r["n_per_period"]): (r["status"], r["flutter_speed_index"])
                for r in csv.DictReader(path.open())}
    built = speeds(tmp_path / case / solver / "convergence.csv")
    committed = speeds(root / reports / case / solver / "convergence.csv")
    stab = root / reports / case / solver / "stability.csv"
    pending = any("pending" in (r["status"], r["stability_status"]) for r in csv.DictReader(stab.open())) \
        if stab.exists() else False
    incomplete = pending or any(s == "missing" for s, _ in committed.values())
    assert rc == (1 if incomplete else 0)                    # a sweep with units missing says so
    assert built == committed and sum(s != "missing" for s, _ in built.values()) >= 3
    if stab.exists():                                        # and the stability scans as far as they got
        def scans(path):
            return [(r["scheme"], r["status"], r["stability_status"], r["stability_limit"],
                     r["stability_failing_so_far"]) for r in csv.DictReader(path.open())]
        assert scans(tmp_path / case / solver / "stability.csv") == scans(stab)


def test_the_committed_stability_scan_rebuilds_from_its_committed_units(tmp_path, monkeypatch):
    """Issue 20, item 6, for the stability scan: both limits of every scheme, as committed, from the
    committed units (196 runs), computing nothing."""
    import csv
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    _no_compute(monkeypatch)
    assert main(["report", "--case", "isogai-a", "--solver", "euler2d", "--results",
                 str(root / "reports/stability-scan/isogai-a/euler2d/units"), "--reports", str(tmp_path),
                 "--json"]) == 0
    def limits(path):
        return {r["scheme"]: (r["stability_limit"], r["accuracy_limit"], r["stability_why_below"])
                for r in csv.DictReader(path.open())}
    built = limits(tmp_path / "isogai-a" / "euler2d" / "stability.csv")
    committed = limits(root / "reports/stability-scan/isogai-a/euler2d/stability.csv")
    assert built == committed and len(built) == 8
    assert committed["hlm4"][:2] == ("39", "39.0") and committed["ca-rk"][0] == "67"


def test_cost_per_flutter_period_counts_solves_pseudo_iterations_and_cpu(stored, tmp_path):
    """Issue 17's cost table: per flutter period, fluid solves (the start-up's left out), the flow's
    pseudo-iterations and CPU seconds, each the median a step over a search's bounded runs times N.
    The expected values are computed here from the runs by hand; a record given pseudo-iterations
    (the linear model iterates none) shows them in the report's per-period table."""
    import copy
    import dataclasses

    from benchsuite.report.rows import cost_rows
    from benchsuite.store import Record

    root, out = stored
    an = out.analysis
    flutter = {}
    for (s, n), (cfg, rec) in an.flutter.items():
        result = copy.deepcopy(rec.result)
        for k, run in enumerate(result["runs"]):
            run["pseudo_iterations"] = (7 + k) * run["steps"] if s == "hlm2" else 0
        flutter[(s, n)] = (cfg, dataclasses.replace(rec, result=result) if isinstance(rec, Record) else rec)
    data = report.collect(dataclasses.replace(an, flutter=flutter))
    rows = {(r["scheme"], r["n_per_period"]): r for r in cost_rows(data)}
    for (s, n), (cfg, rec) in flutter.items():
        ok = [x for x in rec.result["runs"] if x["status"] == "ok" and x["steps"] > 0 and x["fluid_solves"] > 0]
        solves = sorted((x["fluid_solves"] - x["startup_fluid_solves"]) / x["steps"] for x in ok)
        cpu = sorted(x["cpu_time_s"] / x["steps"] for x in ok)
        mid = len(ok) // 2
        med = (lambda v: v[mid] if len(v) % 2 else 0.5 * (v[mid - 1] + v[mid]))
        r = rows[(s, n)]
        assert r["fluid_solves_per_period"] == pytest.approx(med(solves) * n)
        assert r["cpu_time_per_period_s"] == pytest.approx(med(cpu) * n)
        if s == "hlm2":
            assert r["pseudo_iterations_per_period"] == pytest.approx(med(sorted(x["pseudo_iterations"] / x["steps"] for x in ok)) * n)
        else:
            assert r["pseudo_iterations_per_period"] is None
    report.write_reports(data, tmp_path)
    md = (tmp_path / CASE / "theodorsen" / "report.md").read_text()
    assert "Per flutter period (fluid solves / pseudo-iterations / CPU s" in md
    line = next(x for x in md.splitlines() if x.startswith("| hlm2 |") and " / " in x)
    r = rows[("hlm2", 20)]
    assert line.split("|")[2].strip() == (f"{r['fluid_solves_per_period']:.0f} / {r['pseudo_iterations_per_period']:.0f} / "
                                          f"{r['cpu_time_per_period_s']:.3g}")


def test_a_search_whose_every_run_diverged_is_timed_from_its_diverged_runs(stored, tmp_path):
    """Where no run of a search stayed bounded (a scheme unstable at every speed), the cost table times
    its diverged runs up to where each stopped and marks the cells ``‡``, not a blank; figures by hand."""
    import copy
    import dataclasses

    from benchsuite.report.rows import cost_rows

    root, out = stored
    an = out.analysis
    cfg, rec = an.flutter[("hlm2", 40)]
    result = copy.deepcopy(rec.result)
    for k, run in enumerate(result["runs"]):
        run["status"], run["steps"], run["wall_time_s"] = "diverged", 10 * (k + 1), 0.5 * (k + 1) ** 2
    flutter = {**an.flutter, ("hlm2", 40): (cfg, dataclasses.replace(rec, result=result))}
    data = report.collect(dataclasses.replace(an, flutter=flutter))
    rows = {(r["scheme"], r["n_per_period"]): r for r in cost_rows(data)}
    r = rows[("hlm2", 40)]
    per_step = sorted(0.05 * (k + 1) for k in range(len(result["runs"])))       # 0.5 (k+1)^2 / (10 (k+1))
    mid = len(per_step) // 2
    med = per_step[mid] if len(per_step) % 2 else 0.5 * (per_step[mid - 1] + per_step[mid])
    assert r["timed_from"] == "diverged" and r["wall_time_20_periods_s"] == pytest.approx(med * 20 * 40)
    assert rows[("hlm2", 20)]["timed_from"] == "bounded"
    report.write_reports(data, tmp_path)
    md = (tmp_path / CASE / "theodorsen" / "report.md").read_text()
    line = next(x for x in md.splitlines() if x.startswith("| hlm2 | adams |"))
    assert line.split("|")[5].strip() == f"{med * 800:.3g}‡" and "‡" not in line.split("|")[4]


def test_the_report_says_at_which_frequency_an_unstable_scheme_grows():
    """A parasitic root and a response growing at every speed: the growing mode's frequency, its ratio
    to the flutter frequency, the nearest in-vacuo mode, the highest mode's samples a period, and
    whether it turns in the flutter band; figures by hand."""
    import types

    from benchsuite.report.markdown import growing_modes_text
    from benchsuite.report.rows import GROWING_KEYS, growing_mode

    natural, wf = (0.25, 1.0, 2.8), 0.5
    root = {"flutter_speed_index": 0.5, "growing_frequency": 4.0, "runs": []}
    g = growing_mode(root, 20, wf, natural)
    assert (g["kind"], g["vstar"], g["frequency"], g["frequency_ratio"], g["nearest_mode"], g["parasitic"]) == \
        ("parasitic root", 0.5, 4.0, 8.0, 3, True)
    assert g["highest_mode_samples"] == pytest.approx(20 * 0.5 / 2.8)
    runs = [{"vstar": 0.4, "search_growth_rate": 0.3, "frequency": 2.0, "status": "diverged"},
            {"vstar": 0.1, "search_growth_rate": 0.2, "frequency": 0.9, "status": "diverged"},
            {"vstar": 0.2, "search_growth_rate": 0.2, "frequency": 0.6, "status": "ok"}]
    everywhere = growing_mode({"flutter_speed_index": None, "runs": runs}, 20, wf, natural)
    assert (everywhere["kind"], everywhere["vstar"], everywhere["frequency"], everywhere["nearest_mode"]) == \
        ("grows at every V*", 0.1, 0.6, 2)        # the whole run nearest the lowest speed, not the diverged one
    assert everywhere["parasitic"] is False and everywhere["frequency_ratio"] == pytest.approx(1.2)
    assert set(g) == set(GROWING_KEYS)
    rows = [{"scheme": "x", "n_per_period": 20, "status": "unstable", **{f"growing_{k}": v for k, v in g.items()}},
            {"scheme": "y", "n_per_period": 20, "status": "ok", **{f"growing_{k}": None for k in GROWING_KEYS}}]
    text = "\n".join(growing_modes_text(rows, types.SimpleNamespace(natural_frequencies=natural, omega_ref=wf)))
    assert "| x | 20 | root at V\\* = 0.5 | 4 | 8 | 3 (2.8); above every mode | 3.57 | parasitic |" in text
    assert "| y |" not in text


def test_figures_draw_the_pitch_or_a_modal_structure_s_first_mode_or_the_one_that_grows():
    """A pitch-plunge section's figures draw the pitch; a modal structure's (the AGARD wing's q1-q4,
    drawn as "α" before) its first mode, or in a run that grows the coordinate that grew the most."""
    import numpy as np

    from benchsuite.report.figures import _coordinate
    from benchsuite.store import Record

    assert _coordinate(["h", "alpha"]) == (1, "α")
    names = ["q1", "q2", "q3", "q4"]
    assert _coordinate(names) == (0, "q1")
    t = np.arange(8.0)
    q = np.column_stack([np.sin(t), 0.5 * np.sin(t), np.zeros(8), 1e-4 * (-2.0) ** t])
    rec = Record(key="k", kind="stability", config={}, result={"dof_names": names}, _arrays={"t": t, "q": q})
    assert _coordinate(names, rec) == (3, "q4")
