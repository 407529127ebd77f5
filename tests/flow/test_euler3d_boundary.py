"""The ``euler3d-boundary`` study and the framework's boundary search it runs (``benchsuite.boundary``):
each point at its published mass ratio, each search started from the nearest Mach number's root, the
report beside the experiment.  The flutter searches themselves are stubbed here (a real one takes
hours on euler3d); ``benchsuite.flutter``'s own tests test the search."""

from __future__ import annotations

import math
import types

import pytest

from benchsuite.errors import SettingsError
from benchsuite.plugins import default_registry


@pytest.fixture(scope="module")
def case():
    return default_registry().case("agard445.6")


def test_each_point_takes_its_published_mass_ratio(case):
    from benchsuite_plugins.flow.euler3d.studies.boundary import boundary_config, boundary_points

    pts = boundary_points(case, [0.901, 0.499, 0.96], "published")
    assert [(p.mach, p.mu) for p in pts] == [(0.901, 143.92), (0.499, 33.465), (0.96, 225.82)]
    assert [p.mu for p in boundary_points(case, [0.7], "case")] == [None]
    with pytest.raises(SettingsError, match="no flutter point at M 0.7"):
        boundary_points(case, [0.7], "published")
    a, b = (boundary_config(case, p, "hlm4", 50, 8.0, 1e-3) for p in pts[:2])
    assert (a["structure"]["mu"], b["structure"]["mu"]) == (143.92, 33.465) and (a["mach"], b["mach"]) == (0.901, 0.499)
    assert "multigrid" not in a["settings"] and a["settings"]["mesh"] == "coarse"  # stored_settings
    # a point with its own steps per period (M 0.499's light wing): its own N in its key, the rest the study's
    from benchsuite_plugins.flow.euler3d.studies.boundary import n_at

    own = boundary_points(case, [0.901, 0.499], "published", n_at("0.499:100"))
    assert [p.n_per_period for p in own] == [None, 100]
    assert [boundary_config(case, p, "hlm4", 50, 8.0, 1e-3)["n_per_period"] for p in own] == [50, 100]
    assert boundary_config(case, own[0], "hlm4", 50, 8.0, 1e-3) == a      # the other points' keys unchanged
    with pytest.raises(SettingsError, match="option 'n_at'"):
        n_at("0.499=100")


def test_a_published_frequency_set_replaces_the_stiffnesses(case):
    """Option ``frequencies``: the modes' natural frequencies of the tested wing (Yates 1987, NASA
    TM-100492: measured 9.60, 38.10, 50.70, 98.50 Hz; his finite-element model 9.599, 38.165, 48.348,
    91.545 Hz) with the data's mode shapes and modal masses; ``data`` leaves the case (and so every
    stored unit's key) as it is, whose stiffnesses give 9.54, 40.35, 50.22, 97.67 Hz (the data's README)."""
    import numpy as np

    from benchsuite.structure import structure_from_case
    from benchsuite_plugins.flow.euler3d.studies.boundary import boundary_config, boundary_points, with_frequencies

    def hz(c):
        return structure_from_case(c).natural_frequencies() * 239.3 / (2 * math.pi)

    assert with_frequencies(case, "data") == (case, "")
    assert np.allclose(hz(case), [9.54, 40.35, 50.22, 97.67], atol=0.006)
    for name, ref in (("measured", [9.60, 38.10, 50.70, 98.50]), ("yates-fe", [9.599, 38.165, 48.348, 91.545])):
        c, prefix = with_frequencies(case, name)
        assert prefix == f"{name}-frequencies/" and np.allclose(hz(c), ref, rtol=1e-12)
        assert c.structure["generalized_masses"] == case.structure["generalized_masses"]
        p = boundary_points(c, [0.901], "published")[0]
        cfg, base = boundary_config(c, p, "hlm4", 50, 8.0, 1e-3), boundary_config(case, p, "hlm4", 50, 8.0, 1e-3)
        assert cfg["structure"] != base["structure"] and "generalized_stiffnesses" not in cfg["structure"]
    with pytest.raises(SettingsError, match="option 'frequencies'"):
        with_frequencies(case, "nominal")


def test_the_study_continues_from_the_nearest_root_and_reports_against_the_experiment(case, monkeypatch, tmp_path):
    """Stubbed searches return V*_f = 0.4 + (M - 0.9) and omega 0.42 at the mass ratio they were given:
    the order 0.901, 0.499, 0.954, 0.678 starts 0.499 and 0.954 from 0.901's root (not 0.954 from
    the previous, 0.499's) and 0.678 from 0.499's (the nearest found); the report's differences and U_f are those computed here by hand."""
    import benchsuite.flutter as flutter
    import benchsuite.simulate as simulate
    from benchsuite.validate import run_study

    calls, steps, ns = [], [], []

    def fake_search(c, flow, scheme, n, *, periods, vstar_guess, step, xtol, on_run, run_cache):
        calls.append((c.mach, c.structure["mu"], vstar_guess))
        steps.append(step)
        ns.append(n)
        v = 0.4 + (c.mach - 0.9)
        return types.SimpleNamespace(flutter_speed_index=v, flutter_frequency=0.42, status="ok",
                                     runs=[dict(vstar=v, growth_rate=0.0, frequency=0.42)])

    monkeypatch.setattr(flutter, "find_flutter", fake_search)
    monkeypatch.setattr(simulate, "make_solver", lambda c, name: types.SimpleNamespace(steady_info={}))
    study = default_registry().study("euler3d-boundary")
    opts = {"machs": "0.901,0.499,0.954,0.678", "start": 0.38, "n_at": "0.499:100"}
    summary, ctx = run_study(study, tmp_path, opts, quiet=True)
    assert [round(m, 3) for m, _, _ in calls] == [0.901, 0.499, 0.954, 0.678]
    assert ns == [50, 100, 50, 50]
    assert [mu for _, mu, _ in calls] == [143.92, 33.465, 225.82, 68.753]
    starts = [g for _, _, g in calls]
    assert starts[0] == 0.38 and starts[1] == pytest.approx(0.401) and starts[2] == pytest.approx(0.401)
    assert starts[3] == pytest.approx(0.4 + 0.499 - 0.9)
    text = (tmp_path / study.out / "boundary.md").read_text()
    U = 0.401 * 0.2794 * 239.3 * math.sqrt(143.92)     # V* b_s omega_alpha sqrt(mu)
    row = next(line for line in text.splitlines() if line.startswith("| 0.901 |"))
    assert f"{100 * (0.401 / 0.37 - 1):+.1f} %" in row and f"{U:.1f}" in row
    assert f"{100 * (0.42 / 0.4225 - 1):+.1f} %" in row and row.startswith("| 0.901 | 143.92 | 50 |")
    assert any(line.startswith("| 0.499 | 33.465 | 100 |") for line in text.splitlines())
    assert (tmp_path / study.out / "boundary.png").exists() and ctx.computed == 4
    again, ctx2 = run_study(study, tmp_path, opts, quiet=True)
    assert ctx2.computed == 0 and ctx2.reused == 4 and len(calls) == 4
    # a start near the root wants a small first step: not part of a point's key, but its record says it
    run_study(study, tmp_path, {"machs": "0.96", "start": 0.38, "first_step": 0.02}, quiet=True)
    assert steps == [0.1] * 4 + [0.02]
    import json
    searches = sorted(json.loads(p.read_text())["result"]["search"].rpartition(", ")[2]
                      for p in (tmp_path / study.out / "units" / "flutter").glob("*.json"))
    assert searches == ["step 0.02"] + ["step 0.1"] * 4
    # one Mach number twice would search it twice (and print its row twice): refused before any run
    with pytest.raises(SettingsError, match="each Mach number once, got 0.954 twice"):
        run_study(study, tmp_path / "twice", {"machs": "0.954,0.901,0.9540"}, quiet=True)
    assert len(calls) == 5


def test_another_mesh_level_searches_there_and_reports_beside_the_coarse_one(case, monkeypatch, tmp_path):
    """``--set mesh=medium``: the solver is made on the medium level, the units' settings (so their keys)
    say so, and the report goes to ``medium/boundary.*`` without touching the coarse report."""
    import benchsuite.flutter as flutter
    import benchsuite.simulate as simulate
    from benchsuite.validate import run_study

    meshes = []

    def fake_search(c, flow, scheme, n, *, periods, vstar_guess, step, xtol, on_run, run_cache):
        return types.SimpleNamespace(flutter_speed_index=0.39, flutter_frequency=0.42, status="ok", runs=[])

    monkeypatch.setattr(flutter, "find_flutter", fake_search)
    monkeypatch.setattr(simulate, "make_solver", lambda c, name: meshes.append(
        c.solver_settings["euler3d"].get("mesh", "coarse")) or types.SimpleNamespace(steady_info={}))
    study = default_registry().study("euler3d-boundary")
    run_study(study, tmp_path, {"machs": "0.901", "start": 0.38}, quiet=True)
    _, ctx = run_study(study, tmp_path, {"machs": "0.901", "mesh": "medium", "start": 0.38}, quiet=True)
    assert meshes == ["coarse", "medium"] and ctx.computed == 1      # a medium point is a unit of its own
    out = tmp_path / study.out
    assert "mesh medium" in (out / "medium" / "boundary.md").read_text()
    assert "mesh coarse" in (out / "boundary.md").read_text() and (out / "medium" / "boundary.png").exists()
    import json
    settings = sorted(json.loads(p.read_text())["config"]["settings"]["mesh"] for p in (out / "units" / "flutter").glob("*.json"))
    assert settings == ["coarse", "medium"]
    _, same = run_study(study, tmp_path, {"machs": "0.901", "mesh": "coarse", "start": 0.38}, quiet=True)  # the case's own level
    assert same.computed == 0
    with pytest.raises(SettingsError, match="option 'mesh'"):
        run_study(study, tmp_path, {"machs": "0.901", "mesh": "finest"}, quiet=True)


def test_a_frequency_set_searches_its_own_wing_and_reports_beside_the_data_s(case, monkeypatch, tmp_path):
    """``--set frequencies=measured``: the search is given the structure with the measured frequencies
    (Yates 1987: 38.10 Hz first torsion, against the data's 40.35), its point is a unit of its own, and
    the report goes to ``measured-frequencies/boundary.*``, naming the frequencies it used."""
    import benchsuite.flutter as flutter
    import benchsuite.simulate as simulate
    from benchsuite.structure import structure_from_case
    from benchsuite.validate import run_study

    torsion = []

    def fake_search(c, flow, scheme, n, *, periods, vstar_guess, step, xtol, on_run, run_cache):
        torsion.append(structure_from_case(c).natural_frequencies()[1] * 239.3 / (2 * math.pi))
        return types.SimpleNamespace(flutter_speed_index=0.39, flutter_frequency=0.42, status="ok", runs=[])

    monkeypatch.setattr(flutter, "find_flutter", fake_search)
    monkeypatch.setattr(simulate, "make_solver", lambda c, name: types.SimpleNamespace(steady_info={}))
    study = default_registry().study("euler3d-boundary")
    run_study(study, tmp_path, {"machs": "0.901", "start": 0.38}, quiet=True)
    _, ctx = run_study(study, tmp_path, {"machs": "0.901", "start": 0.38, "frequencies": "measured"}, quiet=True)
    assert torsion == pytest.approx([40.35, 38.10], abs=0.005) and ctx.computed == 1
    out = tmp_path / study.out
    assert "9.60, 38.10, 50.70, 98.50 Hz" in (out / "measured-frequencies" / "boundary.md").read_text()
    assert "9.54, 40.35, 50.22, 97.67 Hz" in (out / "boundary.md").read_text()
    with pytest.raises(SettingsError, match="option 'frequencies'"):
        run_study(study, tmp_path, {"machs": "0.901", "frequencies": "nominal"}, quiet=True)


def test_the_committed_boundary_report_is_rebuilt_from_its_committed_units(case, tmp_path):
    """The committed ``reports/agard445.6/euler3d/boundary/`` rebuilds from its committed units with
    nothing computed, at the Mach numbers those units hold, and its table's rows are the committed
    report's, string for string (a change of a unit's key or of the report's arithmetic shows here)."""
    import json
    import shutil
    from pathlib import Path

    from benchsuite.validate import run_study

    study = default_registry().study("euler3d-boundary")
    committed = Path(__file__).resolve().parents[2] / "reports" / study.out
    recs = [json.loads(p.read_text()) for p in (committed / "units" / "flutter").glob("*.json")]
    def points(frequencies):        # the data's stiffnesses, or a published set of frequencies
        return sorted(r["result"]["mach"] for r in recs if r["config"]["settings"]["mesh"] == "coarse" and
                      ("generalized_stiffnesses" in r["config"]["structure"]) == (frequencies == "data"))

    coarse = points("data")
    assert 0.901 in coarse, "the M 0.901 point's unit is missing"
    assert max(p.stat().st_size for p in (committed / "units").rglob("*.json")) < 1_000_000
    shutil.copytree(committed / "units", tmp_path / study.out / "units")
    _, ctx = run_study(study, tmp_path, {"machs": ",".join(f"{m:g}" for m in coarse)}, quiet=True)
    assert ctx.computed == 0 and ctx.reused == len(coarse)

    def rows(path):
        return [line.replace(" (reused)", "") for line in path.read_text().splitlines() if line.startswith("| 0.")]

    assert rows(tmp_path / study.out / "boundary.md") == rows(committed / "boundary.md")
    assert len(rows(committed / "boundary.md")) == len(coarse)
    # and the points with the tested wing's measured frequencies, beside them
    measured = points("measured")
    assert measured, "the measured-frequency points' units are missing"
    _, ctx = run_study(study, tmp_path, {"machs": ",".join(f"{m:g}" for m in measured), "frequencies": "measured"},
                       quiet=True)
    assert ctx.computed == 0 and ctx.reused == len(measured)
    mine = rows(tmp_path / study.out / "measured-frequencies" / "boundary.md")
    assert mine == rows(committed / "measured-frequencies" / "boundary.md") and len(mine) == len(measured)
