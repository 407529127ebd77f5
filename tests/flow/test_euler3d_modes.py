"""The agard445.6 mode shapes: reading them, onto the grid's wall (thin-plate spline), into the volume."""

import numpy as np
import pytest

from benchsuite.api import BenchsuiteError
from benchsuite_plugins.cases.toml_cases import case_dir, load_case
from benchsuite_plugins.flow.euler3d import modes as M
from benchsuite_plugins.flow.euler3d.geometry import AGARD_445_6
from benchsuite_plugins.flow.euler3d.mesh import make_mesh
from benchsuite_plugins.flow.euler3d.quality import cell_volumes

L = 0.5587  # the case's length_unit, m


@pytest.fixture(scope="module")
def case():
    return load_case(case_dir() / "agard445.6.toml")


@pytest.fixture(scope="module")
def data(case):
    return M.read_modes(M.mode_file(case), n_modes=4)


@pytest.fixture(scope="module")
def grid(data):
    mesh = make_mesh("coarse")
    wall = M.wall_modes(mesh, data, L)
    return mesh, wall, M.volume_modes(mesh, wall)


def test_read_the_case_s_modes(case, data):
    assert M.mode_file(case).parent == case_dir() / "agard445.6"
    assert data.points.shape == (1591, 3) and data.shapes.shape == (4, 1591, 3) and data.n_modes == 4
    assert np.abs(data.shapes[..., 2]).max(axis=1) == pytest.approx(0.0376, abs=1e-4)


def _write(tmp_path, text):
    f = tmp_path / "modes.csv"
    f.write_text(text)
    return f


HEAD = "i, x, y, z, dx, dy, dz\n"
ROWS = "".join(f"{n}, {n * 0.1}, 0.0, 0.0, 0.0, 0.0, 0.1\n" for n in range(5))


@pytest.mark.parametrize("text, needle", [
    (None, "no such file"),
    (HEAD + ROWS.replace("0.1\n", "abc\n", 1), "malformed (a value that is not a number"),
    (HEAD + ROWS + "9, 1.0, 0.0\n", "malformed"),
    (HEAD + "".join(ROWS.splitlines(keepends=True)[:2]), "malformed (expected a header and at least 4 rows"),
    ("i, x, y, z, dx, dy\n" + "".join(f"{n}, 0, 0, 0, 0, 0\n" for n in range(5)), "malformed (expected"),
    (HEAD + ROWS.replace("0.1\n", "nan\n", 1), "not finite"),
    (HEAD + ROWS, "1 modes, but the structure has 4"),
])
def test_bad_mode_files_are_one_clear_line(tmp_path, text, needle):
    f = tmp_path / "missing.csv" if text is None else _write(tmp_path, text)
    with pytest.raises(BenchsuiteError) as err:
        M.read_modes(f, n_modes=4)
    msg = str(err.value)
    assert needle in msg and str(f) in msg and "\n" not in msg


def test_interpolation_is_exact_at_the_data_nodes(data):
    f = M.interpolator(data, L)
    got = f(data.points / L).reshape(-1, 4, 3).transpose(1, 0, 2)
    amp = np.abs(data.shapes).max() / L
    assert np.abs(got - data.shapes / L).max() < 1e-7 * amp


def test_interpolation_is_smooth_between_the_nodes(data):
    """Leave 10 % of the nodes out (at random): the spline through the rest predicts them within 2.5 %
    of each mode's amplitude (measured: 0.2, 1.0, 1.5, 0.5 %)."""
    rng = np.random.default_rng(0)
    out = rng.choice(len(data.points), len(data.points) // 10, replace=False)
    keep = np.setdiff1d(np.arange(len(data.points)), out)
    part = M.ModeData(points=data.points[keep], shapes=data.shapes[:, keep])
    pred = M.interpolator(part, L)(data.points[out] / L).reshape(len(out), 4, 3).transpose(1, 0, 2)
    err = np.abs(pred - data.shapes[:, out] / L).max(axis=(1, 2))
    amp = np.abs(data.shapes).max(axis=(1, 2)) / L
    assert np.all(err < 0.025 * amp)


def test_wall_modes_root_nearly_fixed_and_tip_moving(grid):
    mesh, wall, _ = grid
    pts = mesh.wall_points
    root = pts[:, 1] == 0.0
    amp = np.abs(wall).max(axis=(1, 2))
    assert amp == pytest.approx(0.0376 / L, rel=0.02)  # the data's amplitude, on the grid's wall
    assert np.all(np.abs(wall[:, root]).max(axis=(1, 2)) < 5e-4 * amp)  # measured 3e-5 to 2.3e-4
    assert np.all(wall[:, root, 1] == 0.0)


def test_volume_field_is_consistent_on_seam_cut_and_boundaries(grid):
    mesh, wall, V = grid
    ni, kt = mesh.ni, mesh.k_tip
    assert V.shape == (4, *mesh.X.shape)
    assert np.array_equal(V[:, :, 0, : kt + 1], wall[:, mesh.wall_index])
    assert np.array_equal(V[:, ni], V[:, 0])
    assert np.array_equal(V[:, :, 0, kt:], V[:, ::-1, 0, kt:])  # the cut stays closed
    assert np.all(V[:, :, -1] == 0.0) and np.all(V[:, :, :, -1] == 0.0)  # the far fields stay
    assert np.all(V[:, :, :, 0, 1] == 0.0)  # the symmetry plane stays y = 0


def test_deformed_grid_stays_valid_at_flutter_amplitudes(grid):
    mesh, _, V = grid
    for q in ([0.5, 0, 0, 0], [0, -0.5, 0, 0], [0, 0, 0.5, 0], [0, 0, 0, -0.5], [0.3, -0.3, 0.3, -0.3]):
        X = M.deform(mesh.X, V, q)
        assert cell_volumes(X).min() > 0.0
        assert np.all(X[:, :, 0, 1] == 0.0)
    q = np.array([0.2, 0.1, -0.1, 0.05])
    assert M.deform(mesh.X, V, q) == pytest.approx(mesh.X + sum(q[i] * V[i] for i in range(4)), abs=1e-14)


def test_a_folding_deformation_is_an_error_naming_the_amplitudes(grid):
    mesh, _, V = grid
    with pytest.raises(BenchsuiteError, match=r"folds at modal amplitudes q = \[0, 0, 20, 0\] at step 7: cell \("):
        M.deform(mesh.X, V, [0.0, 0.0, 20.0, 0.0], where="at step 7")
    with pytest.raises(BenchsuiteError, match="4 modal amplitudes"):
        M.deform(mesh.X, V, [1.0])


def test_implied_wing_mass_is_the_case_s(case, data):
    m = M.implied_mass(data, case.structure["generalized_masses"], AGARD_445_6)
    assert m == pytest.approx([1.740, 1.695, 1.736, 1.692], abs=6e-4)
    assert m.mean() == pytest.approx(case.structure["modal_mass"], abs=6e-4)
    assert 1 - m.mean() / case.structure["mass"] == pytest.approx(0.081, abs=0.001)


def test_case_mode_fields_check_the_structure_s_mode_count(case, grid, tmp_path):
    import dataclasses

    mesh, wall, V = grid
    w2, V2 = M.case_mode_fields(case, mesh)
    assert np.array_equal(w2, wall) and np.array_equal(V2, V)
    s = dict(case.structure, generalized_masses=case.structure["generalized_masses"][:3],
             generalized_stiffnesses=case.structure["generalized_stiffnesses"][:3], damping_ratios=[0.0] * 3)
    three = dataclasses.replace(case, structure=s)
    with pytest.raises(BenchsuiteError, match="4 modes, but the structure has 3"):
        M.case_mode_fields(three, mesh)
    gone = dataclasses.replace(case, structure=dict(case.structure, mode_shapes="agard445.6/none.csv"))
    with pytest.raises(BenchsuiteError, match="none.csv: no such file"):
        M.case_mode_fields(gone, mesh)
