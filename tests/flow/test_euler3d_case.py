"""The agard445.6 case: its data travel with it, its structure is the general modal model, its
published flutter points, and the dimensional form of a flutter point."""

import fnmatch
import hashlib
import tomllib
from pathlib import Path

import numpy as np
import pytest

from benchsuite.structure import structure_from_case
from benchsuite_plugins.cases.toml_cases import case_dir, load_case
from benchsuite_plugins.flow.euler3d.scaling import WingScaling

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def case():
    return load_case(case_dir() / "agard445.6.toml")


def test_case_is_registered_with_its_defaults(registry, case):
    assert "agard445.6" in registry.names("cases")
    assert case.default_solver == "euler3d" and case.mach == 0.901 and case.structure["mu"] == 143.92
    assert case.solver_settings["euler3d"] == {"mesh": "coarse", "density_basis": "equivalent"}


def test_data_travel_with_the_case_and_install(case):
    d = case_dir() / "agard445.6"
    modes = d / case.structure["mode_shapes"].split("/", 1)[1]
    digest = hashlib.sha256(modes.read_bytes()).hexdigest()
    assert digest in (d / "SOURCE.md").read_text() and digest.startswith("7de5571d")
    assert "Apache License" in (d / "LICENSE-2.0.txt").read_text()
    # every file of the case's folder matches the package-data globs, so an installed copy has it
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["benchsuite_cases"]
    for f in d.iterdir():
        rel = f.relative_to(case_dir()).as_posix()
        assert any(fnmatch.fnmatch(rel, g) for g in globs), rel


def test_structure_is_the_general_modal_model_of_the_data(case):
    st = structure_from_case(case)
    hz = st.natural_frequencies() * 239.3 / (2 * np.pi)
    assert hz == pytest.approx([9.54, 40.35, 50.22, 97.67], abs=0.006)  # the data's own (README)
    assert st.kind == "modal" and st.n_dof == 4 and st.M[0, 0] == 1.0 and st.mu == 143.92


def test_published_flutter_points_are_the_experiments(case):
    pts = case.published["flutter_points"]
    assert [p["mach"] for p in pts] == [0.499, 0.678, 0.901, 0.954, 0.960]
    assert pts[2] == dict(mach=0.901, mu=143.92, flutter_speed_index=0.37, frequency_ratio=0.4225, density=0.09947, speed=296.69)


def test_dimensional_flutter_point_against_the_experiment(case):
    """U_f = V* b_s omega_alpha sqrt(mu) recomputed from each tabulated V* (Yates 1987, the data README):
    within 0.04 % of the tabulated speed (V* has four digits); rho = m / (mu V) within 0.05 %."""
    sc = WingScaling.from_structure(structure_from_case(case))
    for p in case.published["flutter_points"]:
        d = sc.dimensional_flutter(p["flutter_speed_index"], p["frequency_ratio"], p["mu"])
        assert d["speed_m_s"] == pytest.approx(p["speed"], rel=4e-4)
        assert d["density_kg_m3"] == pytest.approx(p["density"], rel=5e-4)
    d = sc.dimensional_flutter(0.37, 0.4225)
    assert d["speed_m_s"] == pytest.approx(296.78, abs=0.01) and d["frequency_hz"] == pytest.approx(16.091, abs=1e-3)
    assert d["dynamic_pressure_pa"] == pytest.approx(0.5 * 0.09945 * 296.78**2, rel=1e-3)


def test_density_basis_scales_only_the_forces(case):
    st = structure_from_case(case)
    eq, test = WingScaling.from_structure(st), WingScaling.from_structure(st, "test")
    assert eq.force_density() == pytest.approx(test.test_density() * 1.716 / 1.867)
    assert eq.force_scale(0.37) / test.force_scale(0.37) == pytest.approx(1.716 / 1.867)
    assert eq.speed(0.37) == test.speed(0.37)  # V* and U_f are the experiment's either way
    # the modal structure's force: 1/2 rho U^2 L^3 C / (m_1 omega^2)
    U = eq.speed(0.37)
    assert eq.force_scale(0.37) == pytest.approx(0.5 * eq.force_density() * U**2 * 0.5587**3 / (2.9107e-4 * 239.3**2))
    assert eq.speed_ratio(0.37) == pytest.approx(U / (0.5587 * 239.3))
    with pytest.raises(Exception, match="density_basis"):
        WingScaling.from_structure(st, "sea-level")


def test_the_case_s_solver_is_installed_and_listed(registry, capsys):
    """The case names euler3d, and the command line lists both."""
    from benchsuite.cli import main

    assert "euler3d" in registry.names("solvers")
    assert main(["list", "solvers"]) == 0 and "euler3d" in capsys.readouterr().out
    assert main(["list", "cases", "--json"]) == 0 and "agard445.6" in capsys.readouterr().out
