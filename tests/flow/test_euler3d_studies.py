"""The euler3d studies' own logic (their runs are slow; the mesh study's end-to-end test is in
test_euler3d_mesh.py)."""

from __future__ import annotations

import json

import pytest

from benchsuite_plugins.flow.euler3d.studies.responses import _estimate, flutter_branch


def test_flutter_branch_is_the_largest_envelope_near_the_reference_frequency():
    modes = [dict(growth_rate=5e-5, frequency=2.04, amplitude=0.003),      # noise far above
             dict(growth_rate=-0.0038, frequency=0.406, amplitude=3.0),    # the flutter branch
             dict(growth_rate=-0.03, frequency=1.35, amplitude=1.6),       # outside 0.5-2 x 0.4225
             dict(growth_rate=0.01, frequency=0.30, amplitude=0.01)]
    assert flutter_branch(modes, 0.4225, 10.0)["frequency"] == 0.406
    assert flutter_branch(modes[:1], 0.4225, 10.0) is None
    # over a long window the small growing mode's envelope, 0.01 e^(0.01 x 600) = 4.0, is the largest
    assert flutter_branch(modes, 0.4225, 600.0)["frequency"] == 0.30


def test_a_long_run_keeps_every_k_th_step_of_its_history_and_its_last(monkeypatch):
    """CA-R-K at N = 1040 over 8 periods is 8,320 steps: its unit keeps every 4th step back from the
    last (2,081 samples, some 230 kB of JSON, under the 1 MB a committed unit may hold); a run of up to
    2,400 steps keeps all; a run stopped at a step that is no multiple of the stride (diverged) keeps
    evenly spaced samples ending on its last; the growth and frequency identified from the kept
    samples are the whole history's."""
    import math
    import types

    import numpy as np

    import benchsuite.simulate as sim
    from benchsuite.analysis import growth_rate
    from benchsuite_plugins.flow.euler3d.studies import responses

    stop = {}

    def fake(case, flow, scheme, vstar, n_per_period, periods, **_):
        t = np.linspace(0.0, 8 * 2 * math.pi / 0.4, 8 * n_per_period + 1)[:stop.get("at")]
        q = np.exp(0.01 * t)[:, None] * np.cos(0.4 * t[:, None] + np.arange(4)[None, :])
        return types.SimpleNamespace(t=t, q=q, status="ok", reason="", fluid_solves=len(t) - 1,
                                     pseudo_iterations=0, threads=2, extra={}, wall_time_s=0.0)

    monkeypatch.setattr(sim, "simulate", fake)
    flow = types.SimpleNamespace(settings={"mesh": "coarse"})
    long = responses.response_run(None, flow, "ca-rk", 0.398, 1040, 8.0)
    assert (long["steps"], long["history_every"], len(long["t"]), long["threads"]) == (8320, 4, 2081, 2)
    full = fake(None, None, None, None, 1040, 8.0)
    assert long["t"][-1] == full.t[-1] and long["t"][1] == full.t[4] and long["q"][2][5] == full.q[20, 2]
    assert len(json.dumps(long)) < 400_000
    short = responses.response_run(None, flow, "hlm4", 0.398, 208, 8.0)
    assert short["history_every"] == 1 and len(short["t"]) == 1665
    kept = growth_rate(np.asarray(long["t"]), np.asarray(long["q"]).T)
    assert kept.growth_rate == pytest.approx(0.01, rel=1e-6) and kept.frequency == pytest.approx(0.4, rel=1e-6)
    stop["at"] = 8000                                                    # 7,999 steps: every 4th from step 3
    cut = responses.response_run(None, flow, "ca-rk", 0.398, 1040, 8.0)
    full = fake(None, None, None, None, 1040, 8.0)
    assert cut["steps"] == 7999 and cut["t"][-1] == full.t[-1] and cut["t"][0] == full.t[3]
    assert np.ptp(np.diff(cut["t"])) < 1e-9 * cut["t"][-1]
    kept = growth_rate(np.asarray(cut["t"]), np.asarray(cut["q"]).T)
    assert kept.growth_rate == pytest.approx(0.01, rel=1e-6)


def test_flutter_estimate_interpolates_the_branch_s_zero_growth():
    runs = [dict(vstar=0.45, branch=dict(growth_rate=0.02, frequency=0.38)),
            dict(vstar=0.30, branch=dict(growth_rate=-0.03, frequency=0.44)),
            dict(vstar=0.37, branch=dict(growth_rate=-0.01, frequency=0.41))]
    v, w = _estimate(runs)
    assert v == pytest.approx(0.37 + 0.08 * 1 / 3) and w == pytest.approx(0.41 - 0.03 / 3)
    assert _estimate(runs[1:]) is None


def test_a_stored_run_is_identified_at_report_time(registry):
    """The report identifies stored histories: a decaying branch at the case's flutter frequency
    beside a faster, smaller second mode is the branch, its growth rate and frequency recovered."""
    import numpy as np

    from benchsuite.simulate import channel_weights
    from benchsuite.structure import structure_from_case
    from benchsuite_plugins.flow.euler3d.studies.responses import identify

    case = registry.case("agard445.6")
    t = np.arange(401) * (2 * np.pi / case.flutter_frequency / 50)
    q1 = 0.01 * np.exp(-0.004 * t) * np.cos(0.41 * t)
    q2 = 0.003 * np.exp(-0.004 * t) * np.cos(0.41 * t + 0.5) + 1e-4 * np.exp(-0.03 * t) * np.cos(1.35 * t)
    rec = dict(t=list(t), q=[list(q1), list(q2), list(1e-6 * q1), list(0 * q1 + 1e-9 * np.cos(2.5 * t))])
    out = identify(rec, case, channel_weights(structure_from_case(case)))
    assert out["branch"]["frequency"] == pytest.approx(0.41, rel=1e-6)
    assert out["branch"]["growth_rate"] == pytest.approx(-0.004, abs=1e-7)
    assert out["frequency"] == pytest.approx(0.41, rel=1e-6)


def test_lifting_surface_slope_of_the_planform():
    """The study's reference from the planform (DATCOM), against the same formula evaluated by hand
    for AGARD 445.6 at M 0.5: A = 3.287, tan L_c/2 = 0.9376, 3.107 per radian."""
    from benchsuite.errors import SettingsError
    from benchsuite_plugins.flow.euler3d.geometry import AGARD_445_6
    from benchsuite_plugins.flow.euler3d.studies.lift import lifting_surface_slope

    assert lifting_surface_slope(AGARD_445_6, 0.5) == pytest.approx(3.1068, abs=5e-4)
    assert lifting_surface_slope(AGARD_445_6, 0.0) < lifting_surface_slope(AGARD_445_6, 0.5)
    with pytest.raises(SettingsError):
        lifting_surface_slope(AGARD_445_6, 1.1)


@pytest.mark.parametrize("name, options", [("euler3d-lift", {}), ("euler3d-responses", {}),
                                           ("euler3d-mesh", {})])
def test_each_committed_report_is_rebuilt_from_its_committed_units(name, options, tmp_path):
    """Issue 20, item 6, for the 3D reports: their units are committed beside them and the study's
    configurations of today still find them (a setting added to euler3d with
    ``keyed_at_default=False`` leaves the keys alone; any other change of a default shows here)."""
    import shutil
    from pathlib import Path

    from benchsuite.plugins import default_registry
    from benchsuite.validate import run_study

    study = default_registry().study(name)
    units = Path(__file__).resolve().parents[2] / "reports" / study.out / "units"
    assert units.is_dir(), f"{units}: the committed report's units are missing"
    assert max(p.stat().st_size for p in units.rglob("*.json")) < 1_000_000
    shutil.copytree(units, tmp_path / study.out / "units")
    _, ctx = run_study(study, tmp_path, options, quiet=True)
    assert ctx.computed == 0 and ctx.reused > 0


def test_coalescence_pairs_the_flutter_branch_with_the_dominant_mode_above_it():
    """Synthetic identifications: the significant modes drop those under 1 % of the largest and the
    non-oscillating ones; the partner is the largest-amplitude mode above the branch (not the next in
    frequency, a heavily damped lag pole here); natural frequencies are sqrt(K / M) / omega_ref."""
    from benchsuite_plugins.flow.euler3d.studies.responses import coalescence, natural_frequencies, significant_modes

    def mode(w, g, a):
        return dict(frequency=w, growth_rate=g, amplitude=a)

    modes = [mode(0.0, -2.0, 5e-3), mode(0.34, -0.01, 6e-3), mode(0.52, -1.0, 7e-4), mode(0.97, -0.08, 5e-3),
             mode(1.34, -0.02, 4e-4), mode(8.9, -0.5, 2e-5)]
    run = dict(vstar=0.3, modes=modes, branch=modes[1])
    assert [m["frequency"] for m in significant_modes(run)] == [0.34, 0.52, 0.97, 1.34]
    [c] = coalescence([run, dict(vstar=0.2, modes=modes, branch=None)])
    assert c["next"]["frequency"] == 0.97 and abs(c["gap"] - 0.63) < 1e-12
    w = natural_frequencies(dict(kind="modal", generalized_stiffnesses=[4.0, 9.0], generalized_masses=[1.0, 1.0],
                                 omega_ref=2.0, mu=10.0))
    assert w == [1.0, 1.5]


def test_samples_of_the_highest_mode_are_the_paper_s():
    """Zhang, Jiang & Ye (2007), sec. 6: their coupling step, N = 26 a flutter period (omega_f / omega_alpha
    = 0.3912), samples the first torsion mode's period 10 times; the data's torsion mode is 40.35 Hz
    against omega_alpha = 239.3 rad/s (1.0595)."""
    from benchsuite_plugins.flow.euler3d.studies.schemes import samples_of_the_highest_mode

    torsion = 40.35 * 2 * 3.141592653589793 / 239.3
    assert samples_of_the_highest_mode(26, 0.3912, [0.25, torsion]) == pytest.approx(10.0, rel=0.05)
    assert samples_of_the_highest_mode(52, 0.4225, [0.25, 2.5646, 1.0]) == pytest.approx(52 * 0.4225 / 2.5646)


def test_deviation_of_a_phase_shifted_response_is_its_chord():
    """cos(w t + phi) against cos(w t): the largest difference is 2 sin(phi / 2) exactly (to the
    sampling of its peak); the
    reference, sampled four times finer, is interpolated onto the run's instants; a weight scales both."""
    import numpy as np

    from benchsuite_plugins.flow.euler3d.studies.schemes import deviation

    w, phi = 0.41, 0.05
    tr = np.linspace(0.0, 8 * 2 * np.pi / w, 1601)
    t = tr[::4]
    ref = dict(t=list(tr), q=[list(np.cos(w * tr)), list(0 * tr)])
    run = dict(t=list(t), q=[list(np.cos(w * t + phi)), list(0 * t)])
    # 50 samples a period see the peak to 1 - cos(pi / 50) = 2e-3 (the spline's own error is far smaller)
    assert deviation(run, ref, None) == pytest.approx(2 * np.sin(phi / 2), rel=2e-3)
    assert deviation(run, ref, [3.0, 1.0]) == pytest.approx(2 * np.sin(phi / 2), rel=2e-3)
    short = dict(t=list(t[:100]), q=[list(np.cos(w * t[:100])), list(0 * t[:100])])
    assert deviation(short, ref, None) < 1e-6          # only the common span counts
    ref_short = dict(t=list(tr[:401]), q=[list(np.cos(w * tr[:401])), list(0 * tr[:401])])  # a reference that stopped
    exact = dict(t=list(t), q=[list(np.cos(w * t)), list(0 * t)])
    assert deviation(exact, ref_short, None) < 1e-6


def test_the_schemes_study_compares_each_run_with_the_reference(tmp_path, monkeypatch):
    """The study end to end on synthetic histories (no CFD): the reference decays at the flutter branch;
    a run with a phase lag deviates by its chord; one with a growing mode at 5.9 omega_alpha is flagged
    parasitic, nearest the highest mode; a bad pair is one clear error."""
    import csv

    import numpy as np

    import benchsuite.simulate
    from benchsuite.errors import BenchsuiteError
    from benchsuite.plugins import default_registry
    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler3d.studies import responses

    def fake(case, flow, scheme, v, n, periods, **_):
        w = case.flutter_frequency
        t = np.arange(int(periods * n) + 1) * (2 * np.pi / w / n)
        q1 = 0.01 * np.exp(-0.004 * t) * np.cos(w * t + (0.05 if scheme == "ia-rk" else 0.0))
        if scheme == "ealm2":
            q1 = q1 + 1e-4 * np.exp(0.02 * t) * np.cos(5.9 * t)
        q = [q1, 0.3 * q1, 1e-3 * q1, 1e-4 * q1]
        return dict(vstar=v, status="ok", reason="", steps=len(t) - 1, fluid_solves=len(t) - 1,
                    pseudo_iterations=20 * (len(t) - 1), wall_time_s=1.0, mesh="coarse", t=list(t),
                    q=[list(x) for x in q])

    monkeypatch.setattr(benchsuite.simulate, "make_solver", lambda *a, **k: None)
    monkeypatch.setattr(responses, "response_run", fake)
    study = default_registry().study("euler3d-schemes")
    _, ctx = run_study(study, tmp_path, options={"runs": "ia-rk:35,ealm2:83,hlm4:52", "reference": "hlm4:208"},
                       quiet=True)
    assert ctx.computed == 4
    rows = {r["scheme"] + r["role"]: r for r in csv.DictReader((tmp_path / study.out / "schemes.csv").open())}
    assert float(rows["hlm4run"]["deviation"]) < 1e-5 and rows["hlm4run"]["growing_frequency"] == ""
    assert float(rows["ia-rkrun"]["deviation"]) == pytest.approx(2 * np.sin(0.025), rel=0.02)
    assert float(rows["hlm4reference"]["branch_growth"]) == pytest.approx(-0.004, abs=1e-6)
    assert float(rows["ealm2run"]["growing_frequency"]) == pytest.approx(5.9, rel=1e-3)
    assert rows["ealm2run"]["growing_parasitic"] == "True" and rows["ealm2run"]["growing_nearest_mode"] == "4"
    assert (tmp_path / study.out / "schemes.png").stat().st_size > 10_000
    assert "| ealm2 | 83 |" in (tmp_path / study.out / "schemes.md").read_text()
    for bad in ("hlm4", "hlm4:x", "nope:40", "hlm4:1"):
        with pytest.raises(BenchsuiteError):      # the CLI's exit 2, before any run
            run_study(study, tmp_path, options={"runs": bad}, quiet=True)


def test_the_near_flutter_runs_are_fractions_of_the_root_drawn_as_fig9(tmp_path, monkeypatch):
    """The paper's Fig. 9 runs: 0.98, 1.00 and 1.02 of V*_f (four digits: 0.3769, 0.3846, 0.3923 of the
    default 0.3846), computed beside ``vstars`` and drawn one column each in fig9.png; responses_vs_vstar.png
    keeps ``vstars``'.  Synthetic runs (the real ones take 15 min each) grow at 0.2 (V* - 0.3846) at
    omega 0.42: the estimate between the bracketing runs is 0.3846, which only the near runs bracket."""
    import numpy as np

    import benchsuite.simulate as simulate
    from benchsuite.plugins import default_registry
    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler3d.studies import responses

    def fake_run(case, flow, scheme, v, n, periods, **_):
        t = np.arange(401) * (2 * np.pi / case.flutter_frequency / n)
        q1 = 0.01 * np.exp(0.2 * (v - 0.3846) * t) * np.cos(0.42 * t)
        return dict(vstar=float(v), status="ok", reason="", steps=400, fluid_solves=400, pseudo_iterations=1,
                    wall_time_s=1.0, mesh="coarse", t=list(t), q=[list(q1), list(0.3 * q1), list(1e-3 * q1), list(1e-4 * q1)])

    monkeypatch.setattr(responses, "response_run", fake_run)
    monkeypatch.setattr(simulate, "make_solver", lambda c, name: None)
    study = default_registry().study("euler3d-responses")
    summary, ctx = run_study(study, tmp_path, {"vstars": "0.30,0.45"}, quiet=True)
    assert ctx.computed == 5
    out = tmp_path / study.out
    vs = sorted(json.loads(p.read_text())["config"]["vstar"] for p in (out / "units" / "response-3d").glob("*.json"))
    assert vs == [0.3, 0.3769, 0.3846, 0.3923, 0.45]
    assert summary["estimate"]["vstar"] == pytest.approx(0.3846, abs=1e-4)
    md = (out / "responses.md").read_text()
    assert "0.98, 1, 1.02 of V*_f = 0.3846" in md and "(fig9.png)" in md and (out / "fig9.png").exists()
    # not responses.png, which a sweep of the case on euler3d writes into the same folder
    assert (out / "responses_vs_vstar.png").exists() and not (out / "responses.png").exists()
    (out / "fig9.png").unlink()
    _, again = run_study(study, tmp_path, {"vstars": "0.30,0.45", "near": ""}, quiet=True)
    assert again.computed == 0 and not (out / "fig9.png").exists()
    from benchsuite.errors import SettingsError
    with pytest.raises(SettingsError, match="option 'vf'"):
        responses.near_vstars("1.0", 0.0)

