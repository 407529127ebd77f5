"""The euler3d O-H grid: layout, validity, seam and cut, wall on the wing, far field, levels, quality."""

import numpy as np
import pytest

from benchsuite.api import BenchsuiteError
from benchsuite_plugins.flow.euler3d import quality as Q
from benchsuite_plugins.flow.euler3d.geometry import AGARD_445_6, half_thickness
from benchsuite_plugins.flow.euler3d.mesh import LEVELS, make_mesh, tanh_stretching


@pytest.fixture(scope="module")
def coarse():
    return make_mesh("coarse")


@pytest.fixture(scope="module")
def small():
    return make_mesh("coarse", ni=32, nj=8, n_wing=6, n_cap=2, n_out=4)


def test_layout_and_levels(coarse):
    m = coarse
    assert m.X.shape == (m.ni + 1, m.nj + 1, m.nk + 1, 3) and m.X.dtype == np.float64
    assert (m.ni, m.nj, m.nk) == (96, 28, 40) and m.n_cells == 107520 and m.level == "coarse"
    assert m.k_tip == m.k_wing + 3 and m.X[0, 0, m.k_wing, 1] == pytest.approx(0.762 / 0.5587)
    cells = [np.prod(LEVELS[lv].counts()) for lv in ("coarse", "medium", "fine")]
    assert cells == [107520, 8 * 107520, 64 * 107520]
    assert make_mesh("coarse") is m and len(m.digest()) == 16


def test_levels_nest_exactly(coarse):
    """The stretchings are functions sampled 2x as densely: every other medium node is a coarse node."""
    med = make_mesh("medium")
    assert np.array_equal(med.X[::2, ::2, ::2], coarse.X)
    assert med.k_tip == 2 * coarse.k_tip


@pytest.mark.parametrize("name", ["coarse", "small"])
def test_every_cell_volume_is_positive(name, request):
    m = request.getfixturevalue(name)
    assert Q.cell_volumes(m.X).min() > 0.0


def test_volumes_and_face_vectors_close_each_cell(small):
    X = small.X
    Si, Sj, Sk = Q.face_vectors(X)
    net = Si[1:] - Si[:-1] + Sj[:, 1:] - Sj[:, :-1] + Sk[:, :, 1:] - Sk[:, :, :-1]
    assert np.abs(net).max() < 1e-13 * np.abs(Si).max()
    # a rigid rotation and translation leaves every volume as it was
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    v0 = Q.cell_volumes(X)
    assert Q.cell_volumes(X @ R.T + [1.0, -2.0, 0.5]) == pytest.approx(v0, rel=1e-7, abs=1e-15)
    # the layout's right-handed unit cube has volume +1
    g = np.stack(np.meshgrid([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], indexing="ij"), axis=-1)
    cube = np.stack([-g[..., 0], g[..., 2], g[..., 1]], axis=-1)  # i -> -x, j -> +z, k -> +y (upper surface)
    assert Q.cell_volumes(cube)[0, 0, 0] == pytest.approx(1.0)


def test_periodic_seam_and_cut_are_consistent(coarse):
    m = coarse
    X, ni, kt = m.X, m.ni, m.k_tip
    assert np.array_equal(X[ni], X[0])
    # past the tip node (i, 0, k) is node (ni - i, 0, k) bit for bit: cell (i, 0, k) faces (ni-1-i, 0, k)
    for k in range(kt, m.nk + 1):
        assert np.array_equal(X[:, 0, k], X[::-1, 0, k])
    assert not np.allclose(X[1, 0, kt - 1], X[ni - 1, 0, kt - 1])  # the wall before it is open
    Sj = Q.face_vectors(X)[1][:, 0]
    i = np.arange(ni)
    assert np.array_equal(Sj[i, kt:], -Sj[ni - 1 - i, kt:])
    # the whole grid is symmetric in z (symmetric section, no twist)
    mirror = X[::-1].copy()
    mirror[..., 2] *= -1
    assert np.array_equal(mirror, X)


def test_wall_nodes_lie_on_the_wing(coarse):
    m = coarse
    P = AGARD_445_6.in_root_chords()
    w = m.X[:, 0, : m.k_wing + 1]  # the wing proper, root to tip
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    xi = (x - P.x_le(y)) / P.chord(y)
    assert xi.min() == pytest.approx(0.0, abs=1e-12) and xi.max() == pytest.approx(1.0, abs=1e-12)
    zt = P.chord(y) * half_thickness(xi)
    # to round-off, amplified at the leading edge where y_t ~ sqrt(x) (an x off by 1e-16 is 5e-10 in z)
    assert np.abs(np.abs(z) - zt).max() < 1e-9
    assert np.abs(np.abs(z) - zt)[np.abs(xi) > 1e-6].max() < 1e-13
    assert np.all(z[1 : m.ni // 2] >= 0.0) and np.all(z[m.ni // 2 + 1 : m.ni] <= 0.0)  # upper surface first
    # the closed tip: the thickness falls as sqrt(1 - eta^2) to zero at k_tip
    cap = m.X[:, 0, m.k_wing : m.k_tip + 1, 2]
    tmax = np.abs(cap).max(axis=0)
    d = m.X[0, 0, m.k_tip, 1] - m.X[0, 0, m.k_wing, 1]
    eta = (m.X[0, 0, m.k_wing : m.k_tip + 1, 1] - m.X[0, 0, m.k_wing, 1]) / d
    # (to 1e-6: the nodes sit at slightly different chord positions as the section thins)
    assert tmax == pytest.approx(tmax[0] * np.sqrt(1 - eta**2), rel=1e-6) and tmax[-1] == 0.0
    assert d == pytest.approx(tmax[0], rel=1e-3)  # round at its thickest


def test_wall_node_map_lists_each_wall_point_once(coarse):
    m = coarse
    idx, pts = m.wall_index, m.wall_points
    assert idx.shape == (m.ni + 1, m.k_tip + 1) and idx.max() == len(pts) - 1
    assert np.array_equal(pts[idx], m.X[:, 0, : m.k_tip + 1])
    assert len(np.unique(np.round(pts, 12), axis=0)) == len(pts)


def test_far_field_and_symmetry_plane(coarse):
    m = coarse
    assert Q.far_field_distance(m) >= 10.0
    assert np.all(m.X[:, :, 0, 1] == 0.0)  # the root symmetry plane, exactly
    assert np.ptp(m.X[:, :, -1, 1]) == 0.0  # the spanwise far field is a plane
    with pytest.raises(BenchsuiteError, match="10 root chords"):
        make_mesh("coarse", far_field=5.0)


def test_unknown_level():
    with pytest.raises(BenchsuiteError, match="unknown mesh level 'huge'; known: coarse, medium, fine"):
        make_mesh("huge")


def test_tanh_stretching_end_spacings():
    n = 40
    xi = np.arange(n + 1) / n
    s = tanh_stretching(xi, n, 0.002, 0.01)
    ds = np.diff(s)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0) and np.all(ds > 0)
    # the end slopes are exact; the first and last intervals, their finite differences, within 10 %
    assert ds[0] == pytest.approx(0.002, rel=0.1) and ds[-1] == pytest.approx(0.01, rel=0.1)
    s1 = tanh_stretching(xi, n, 0.002)
    assert np.diff(s1)[0] == pytest.approx(0.002, rel=0.1) and s1[-1] == pytest.approx(1.0)
    with pytest.raises(BenchsuiteError, match="stretching"):
        tanh_stretching(xi, n, 0.5)


def test_quality_and_where_its_extremes_lie(coarse, tmp_path):
    m = coarse
    f = Q.quality_fields(m)
    q = Q.mesh_quality(m, f)
    where = Q.quality_extremes(m, f)
    assert q["n_cells"] == m.n_cells and q["min_volume"] > 0
    i, j, k, x, y, z = where["min_volume"]
    assert f["volume"][i, j, k] == q["min_volume"]
    i, j, k = where["max_volume_ratio_k"][:3]
    assert f["ratio_k"][i, j, k] == q["max_volume_ratio_k"]
    # the in-section grid is conformal: near orthogonal (under 2 degrees)
    assert q["max_skewness_ij"] < np.sin(np.radians(2.0))
    assert q["wall_spacing"] == pytest.approx(f["wall_height"].mean())
    assert q["far_field_distance"] >= 10.0
    png = Q.plot_mesh(m, tmp_path / "mesh.png")
    assert png.stat().st_size > 10_000


def test_mesh_study_reports_each_level_and_reuses_its_units(tmp_path, capsys):
    """``benchsuite validate euler3d-mesh`` tabulates the quality of each level from stored units; a
    second call computes nothing (every unit reused) and writes the same table."""
    from benchsuite.cli import main

    args = ["validate", "euler3d-mesh", "--set", "levels=coarse", "--set", "figure=", "--reports", str(tmp_path),
            "--json"]
    assert main(args) == 0
    out = tmp_path / "meshes" / "euler3d"
    report = (out / "report.md").read_text()
    assert "| coarse | 96 x 28 x 40 = 107,520 |" in report and "Every cell has a positive volume." in report
    csv = (out / "quality.csv").read_text().splitlines()
    assert csv[0].startswith("level,ni,nj,nk,n_cells") and csv[1].startswith("coarse,96,28,40,107520")
    units = list((out / "units").rglob("*.json"))
    assert len(units) == 1
    capsys.readouterr()
    assert main(args) == 0
    assert (out / "report.md").read_text().split("\n", 5)[-1] == report.split("\n", 5)[-1]
