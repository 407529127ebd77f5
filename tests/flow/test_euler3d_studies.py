"""The euler3d studies' own logic (their runs are slow; the mesh study's end-to-end test is in
test_euler3d_mesh.py)."""

from __future__ import annotations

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


@pytest.mark.parametrize("name", ["euler3d-lift", "euler3d-responses", "euler3d-mesh"])
def test_each_committed_report_is_rebuilt_from_its_committed_units(name, tmp_path):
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
    _, ctx = run_study(study, tmp_path, quiet=True)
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
    w = natural_frequencies(dict(generalized_stiffnesses=[4.0, 9.0], generalized_masses=[1.0, 1.0], omega_ref=2.0))
    assert w == [1.0, 1.5]
