import math

import pytest

from benchsuite.flutter import find_flutter
from benchsuite.simulate import make_solver, resolve_case


def test_hlm4_n200_matches_monolithic_flutter_speed():
    """Issue 2: on typical-section with theodorsen, hlm4 at N = 200 agrees with the monolithic
    eigenvalue flutter speed index to 0.2% (the search starts from the case's V*, not the answer)."""
    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    vf, wf = flow.reference_flutter(c, c.mach)
    res = find_flutter(c, flow, "hlm4", 200, vstar_guess=c.vstar)
    assert res.status == "ok"
    assert res.flutter_speed_index == pytest.approx(vf, rel=2e-3)
    assert res.flutter_frequency == pytest.approx(wf, rel=2e-3)
    assert len(res.runs) >= 3


def test_ca_rk_converges_from_above_at_first_order():
    """CA-R-K (forces frozen over the step) on typical-section: its flutter speed lies above the exact
    one at both N (+0.39 % at N = 100, +0.22 % at 200, measured at 7788a25) and the error roughly halves
    as N doubles.  (On Isogai's case with euler2d it converges from below: the sign is the case's.)"""
    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    vf, _ = flow.reference_flutter(c, c.mach)
    e = [find_flutter(c, flow, "ca-rk", n).flutter_speed_index / vf - 1 for n in (100, 200)]
    assert e[0] > 0 and e[1] > 0
    assert 1.6 < e[0] / e[1] < 2.5


def test_unstable_scheme_reports_unstable():
    c = resolve_case("typical-section")
    res = find_flutter(c, "theodorsen", "ealm4", 12, periods=6)
    assert res.status == "unstable" and res.flutter_speed_index is None


def test_a_parasitic_modes_root_is_no_flutter_speed(monkeypatch):
    """A root beyond which the mode that grows turns far outside the flutter frequency (EALM4 on the
    Isogai case at N = 80: a mode at 26 omega_f growing above V* = 0.2575 while the flutter mode decays
    below) is reported as the scheme's instability, not as a flutter speed; a root beyond which the
    flutter mode grows is kept."""
    import types

    from benchsuite import flutter, search_runs
    from benchsuite.simulate import flutter_frequency

    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    wf = flutter_frequency(c, flow)
    root = 0.4

    import numpy as np

    def response(case, flow_, scheme, vstar, **kw):
        return types.SimpleNamespace(vstar=vstar, status="ok", reason="", t=np.zeros(17), fluid_solves=1,
                                     startup_fluid_solves=0, pseudo_iterations=0, wall_time_s=0.0,
                                     fluid_wall_time_s=0.0, period=2 * np.pi / wf, n_per_period=80)

    def fake(above_frequency, below_frequency=0.75 * wf):
        return lambda resp: (0.004, above_frequency) if resp.vstar > root else (-0.014, below_frequency)

    monkeypatch.setattr(flutter, "simulate", response)
    monkeypatch.setattr(search_runs, "_identify", fake(26.0 * wf))
    for guess in (0.83, 0.3):  # from above and from below: the last point on either side of the root
        res = find_flutter(c, flow, "ealm4", 80, vstar_guess=guess)
        assert res.status == "unstable" and res.flutter_speed_index is None
        # one search, one rule: a parasitic root is refined only to PARASITIC_XTOL of the start
        assert res.parasitic_root == pytest.approx(root, abs=flutter.PARASITIC_XTOL * guess)
        assert res.flutter_frequency is None and res.search_status == "ok" and res.parasitic_stop
        assert res.parasitic_frequency == pytest.approx(26.0 * wf)
    # the flutter mode growing above is flutter, whatever decays below (here a parasitic mode)
    for below in (0.75 * wf, 26.0 * wf):
        monkeypatch.setattr(search_runs, "_identify", fake(1.02 * wf, below))
        res = find_flutter(c, flow, "ealm4", 80, vstar_guess=0.83)
        assert res.status == "ok" and res.flutter_speed_index == pytest.approx(root, rel=1e-5)
        assert res.parasitic_root is None and res.flutter_frequency == pytest.approx(1.02 * wf)


def test_benchsuite_flutter_and_a_sweep_unit_find_the_same_root(tmp_path, capsys):
    """One search for everyone (issue 20): `benchsuite flutter` and the sweep's flutter unit of the same
    configuration (case, solver, scheme, N, periods, start at the reference, the default search) give
    the same root to the last digit, and the same runs."""
    import json

    from benchsuite.cli import main
    from benchsuite.executors import SerialExecutor
    from benchsuite.store import ResultsStore
    from benchsuite.sweep import make_plan, run_sweep

    rc = main(["flutter", "--case", "typical-section", "--scheme", "hlm2", "--n-per-period", "40", "--periods", "6",
               "--json"])
    cli = json.loads(capsys.readouterr().out)
    assert rc == 0 and cli["status"] == "ok"
    plan = make_plan(resolve_case("typical-section"), "theodorsen", ["hlm2"], [40], periods=6.0, tables="convergence")
    out = run_sweep(plan, ResultsStore(tmp_path), SerialExecutor())
    (cfg, rec), = out.analysis.flutter.values()
    assert rec.result["flutter_speed_index"] == cli["flutter_speed_index"]
    assert rec.result["flutter_frequency"] == cli["flutter_frequency"]
    assert rec.result["n_runs"] == cli["runs"]


def test_an_unknown_growing_frequency_is_no_verdict_on_the_root():
    """A diverged run may have no identified frequency (stored as None): it neither makes the root a
    parasitic mode's nor hides a growing run whose frequency is known."""
    from benchsuite.flutter import growing_run, root_status

    runs = [dict(vstar=0.80, search_growth_rate=-0.01, frequency=1.0),
            dict(vstar=0.81, search_growth_rate=0.02, frequency=None),        # diverged, nearest the root
            dict(vstar=0.83, search_growth_rate=0.03, frequency=1.01)]
    assert growing_run(runs, 0.805)["vstar"] == 0.83
    base = dict(status="ok", flutter_speed_index=0.805, runs=runs)
    assert root_status(base, 1.0) == "ok"
    assert root_status(dict(base, growing_frequency=None, runs=runs[:2]), 1.0) == "ok"    # nothing known: no verdict
    assert root_status(dict(base, growing_frequency=26.0), 1.0) == "unstable"
    # a diverged run's frequency is its breakdown's: a whole growing run, however farther, is the witness
    blown = [runs[0], dict(vstar=0.81, search_growth_rate=0.34, frequency=5.2, status="diverged"),
             dict(vstar=0.83, search_growth_rate=0.03, frequency=1.01, status="ok")]
    assert growing_run(blown, 0.805)["vstar"] == 0.83
    assert root_status(dict(base, runs=blown), 1.0) == "ok"
    assert growing_run(blown[:2], 0.805)["vstar"] == 0.81          # none whole: the diverged one


def test_a_search_stopped_part_way_resumes_from_its_stored_runs(tmp_path):
    """``run_cache``: a search whose third run is interrupted, run again with the runs it stored, asks
    for the same speeds, recomputes only from the interrupted one and finds the root of an
    uninterrupted search to the last digit (stored through JSON, as a study's store keeps them)."""
    import json

    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    plain = find_flutter(c, flow, "hlm4", 100, vstar_guess=c.vstar)
    store: dict[float, str] = {}
    computed: list[float] = []

    class Stop(Exception):
        pass

    def cache(limit):
        def run_cache(v, compute):
            if v in store:
                return json.loads(store[v])
            if len(computed) == limit:
                raise Stop
            computed.append(v)
            rec = compute()
            store[v] = json.dumps({k: (None if isinstance(x, float) and x != x else x) for k, x in rec.items()
                                   if k != "_response"})
            return rec
        return run_cache

    with pytest.raises(Stop):
        find_flutter(c, flow, "hlm4", 100, vstar_guess=c.vstar, run_cache=cache(2))
    assert len(store) == 2
    resumed = find_flutter(c, flow, "hlm4", 100, vstar_guess=c.vstar, run_cache=cache(1000))
    assert resumed.flutter_speed_index == plain.flutter_speed_index
    assert [r["vstar"] for r in resumed.runs] == [r["vstar"] for r in plain.runs]
    assert len(computed) == len(plain.runs)  # each speed computed once over both calls


def test_a_root_approached_from_one_side_ends_the_search_within_tol(monkeypatch):
    """The AGARD wing at M 0.954 (its stored runs: growth +4.1e-4, +1.6e-5, +3.5e-8 at V* 0.32486,
    0.32186, 0.32172): a growth rate that curves toward its root from one side, so that each secant
    step 10 % past the predicted root still falls short of it.  Where the predicted root is within
    ``xtol`` of the last run, that is the root, as in the refinement: no further run (each an 18-minute
    3D simulation) closer to it than the tolerance.  A made-up growth rate of that shape,
    0.118 (V* - 0.3217) + 2 (V* - 0.3217)^2, from the boundary search's start 0.3846, step 0.03."""
    import types

    import numpy as np

    from benchsuite import flutter, search_runs
    from benchsuite.simulate import flutter_frequency

    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    wf = flutter_frequency(c, flow)
    root, tol = 0.3217, 1e-3 * 0.3846

    def response(case, flow_, scheme, vstar, **kw):
        return types.SimpleNamespace(vstar=vstar, status="ok", reason="", t=np.zeros(17), fluid_solves=1,
                                     startup_fluid_solves=0, pseudo_iterations=0, wall_time_s=0.0,
                                     fluid_wall_time_s=0.0, period=2 * np.pi / wf, n_per_period=50)

    monkeypatch.setattr(flutter, "simulate", response)
    monkeypatch.setattr(search_runs, "_identify",
                        lambda resp: (0.118 * (resp.vstar - root) + 2.0 * (resp.vstar - root) ** 2, wf))
    res = find_flutter(c, flow, "hlm4", 50, vstar_guess=0.3846, step=0.03, xtol=1e-3)
    vs = [r["vstar"] for r in res.runs]
    assert res.status == "ok" and res.flutter_speed_index == pytest.approx(root, abs=tol)
    assert all(g > 0 for g in (r["growth_rate"] for r in res.runs))       # never bracketed: not needed
    assert min(abs(a - b) for i, a in enumerate(vs) for b in vs[i + 1:]) > tol
    assert len(vs) == 6


def test_a_diverged_run_is_no_secant_point(monkeypatch):
    """The AGARD wing at M 0.678 (its stored runs): the flutter branch flat at -0.0275 up to V* 0.415,
    then steeply up through its root 0.4585 (hard flutter); the run at 0.496 diverged, its growth rate
    identified over the breakdown +0.34 (the flutter mode's there is some +0.05).  A secant through that
    value crept toward the root (0.449, 0.451: 10 runs in all); a diverged run says only "growing",
    so the step from it is regula falsi/bisection of the bracket.  A made-up growth rate of that
    shape from the boundary search's start 0.3846, step 0.03, whose runs above 0.48 diverge (identified
    at +0.34 and 5.2 times the flutter frequency, as there): the root in 7 runs (the old rules took 9,
    their last a second diverged run at 0.480, and then judged the root a parasitic mode's by that
    run's breakdown frequency: a diverged run is the growing mode's witness only where no whole run is)."""
    import types

    import numpy as np

    from benchsuite import flutter, search_runs
    from benchsuite.simulate import flutter_frequency

    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    wf = flutter_frequency(c, flow)
    root = 0.4585

    def growth(v):
        return -0.0275 + 0.0275 / (root - 0.44) * max(v - 0.44, 0.0)

    def response(case, flow_, scheme, vstar, **kw):
        return types.SimpleNamespace(vstar=vstar, status="diverged" if vstar > 0.48 else "ok", reason="",
                                     t=np.zeros(17), fluid_solves=1, startup_fluid_solves=0, pseudo_iterations=0,
                                     wall_time_s=0.0, fluid_wall_time_s=0.0, period=2 * np.pi / wf, n_per_period=50)

    monkeypatch.setattr(flutter, "simulate", response)
    monkeypatch.setattr(search_runs, "_identify",
                        lambda resp: (0.34, 5.2 * wf) if resp.vstar > 0.48 else (growth(resp.vstar), wf))
    res = find_flutter(c, flow, "hlm4", 50, vstar_guess=0.3846, step=0.03, xtol=1e-3)
    vs = [r["vstar"] for r in res.runs]
    assert res.status == "ok" and res.flutter_speed_index == pytest.approx(root, abs=1e-3 * 0.3846)
    assert any(r["status"] == "diverged" for r in res.runs)
    assert len(vs) == 7, vs


@pytest.mark.parametrize("root", [0.43, 0.445, 0.46, 0.50])
def test_a_diverged_bracket_end_never_sets_the_root(monkeypatch, root):
    """Hard flutter whose runs diverge just above the root (0.001-0.01 past it, the branch flat up to
    a knee 0.005-0.02 below it): the diverged end's inflated growth (+0.34) enters no secant and no
    regula falsi (it would put the next speed on the bracket's decaying end and end the search there,
    up to 15 tolerances off: root 0.445, diverged at 0.447, returned 0.4394), so every root is found
    within two tolerances (a review's probe of 2,220 such shapes found none further)."""
    import types

    import numpy as np

    from benchsuite import flutter, search_runs
    from benchsuite.simulate import flutter_frequency

    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    wf = flutter_frequency(c, flow)
    shape = {}

    def growth(v):
        knee = root - shape["knee"]
        return -0.0275 + 0.0275 / (root - knee) * max(v - knee, 0.0)

    def response(case, flow_, scheme, vstar, **kw):
        return types.SimpleNamespace(vstar=vstar, status="diverged" if vstar > root + shape["blow"] else "ok",
                                     reason="", t=np.zeros(17), fluid_solves=1, startup_fluid_solves=0,
                                     pseudo_iterations=0, wall_time_s=0.0, fluid_wall_time_s=0.0,
                                     period=2 * np.pi / wf, n_per_period=50)

    monkeypatch.setattr(flutter, "simulate", response)
    monkeypatch.setattr(search_runs, "_identify", lambda resp: (
        (0.34, 5.2 * wf) if resp.vstar > root + shape["blow"] else (growth(resp.vstar), wf)))
    errors = []
    for knee in (0.005, 0.02):
        for blow in (0.001, 0.003, 0.01):
            for v0, step in ((0.3846, 0.03), (0.40, 0.01)):
                shape.update(knee=knee, blow=blow)
                res = find_flutter(c, flow, "hlm4", 50, vstar_guess=v0, step=step, xtol=1e-3)
                errors.append((res.root - root) / (1e-3 * v0) if res.root is not None else math.inf)
    assert max(abs(e) for e in errors) <= 2.0, errors
