"""The euler3d grid generator and the euler3d kernels together (two independent implementations of
the same layout): the kernels accept the generated O-H grid, their volumes are the grid's own
quality volumes, and a uniform stream is an exact solution on it (with the wall made transparent,
the cut, the symmetry plane and the far fields are the only boundaries it meets)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchsuite_plugins.flow.euler3d import quality
from benchsuite_plugins.flow.euler3d.kernels import Euler3DKernels
from benchsuite_plugins.flow.euler3d.mesh import make_mesh


def test_the_kernels_take_the_generated_grid_and_keep_a_uniform_stream_on_it():
    m = make_mesh("coarse", ni=32, nj=8, n_wing=6, n_cap=2, n_out=4)
    k = Euler3DKernels(m.X / 1.0, m.k_tip, transparent_wall=True)
    v_kernels = k.vol.to_numpy()
    v_mesh = quality.cell_volumes(m.X)
    assert v_kernels.min() > 0.0
    np.testing.assert_allclose(v_kernels, v_mesh, rtol=1e-10, atol=1e-14 * v_mesh.max())
    w = k.set_freestream(0.9, math.radians(1.0))
    k.set_dissipation(0.5, 1.0 / 32.0)
    k.fill(*w)
    k.residual()
    R = k.R.to_numpy()
    scale = np.abs(k.U.to_numpy()).max() * np.abs(k.Si.to_numpy()).max()
    assert np.abs(R).max() < 1e-11 * scale


def test_a_folded_cell_is_a_clear_error_naming_it():
    from benchsuite_plugins.flow.euler3d.kernels import FoldedCellError

    m = make_mesh("coarse", ni=32, nj=8, n_wing=6, n_cap=2, n_out=4)
    k = Euler3DKernels(m.X, m.k_tip, transparent_wall=True)
    X = m.X.copy()
    X[5, 3, 4] += 10.0 * (X[5, 4, 4] - X[5, 2, 4])      # one interior node thrown across its neighbours
    with pytest.raises(FoldedCellError, match=r"folds cell \(i, j, k\) = \("):
        k.move_grid(X)
    left_handed = m.X.copy()
    left_handed[..., 2] *= -1.0
    with pytest.raises(FoldedCellError, match="cells not positive"):
        Euler3DKernels(left_handed, m.k_tip, transparent_wall=True)


def test_a_uniform_pressure_loads_the_half_wing_only_through_its_open_root():
    """Generalised forces of rigid translations under a uniform excess pressure c: the wall (upper,
    lower surface and closed tip) is a closed surface but for its root section in the symmetry
    plane, so its area vectors sum to the root section's area vector exactly: no x or z force, and
    a y force of -c times the root section's area, 2 c_r^2 int_0^1 y_t dx of the NACA 65A004 table
    (integrated here by quad, independently of the grid), to the faceted grid's accuracy: measured
    -0.29 %, -0.072 %, -0.018 % at ni = 48, 96, 192 (second order)."""
    from scipy.integrate import quad

    from benchsuite_plugins.flow.euler3d.forces import generalized_forces, wall_face_modes
    from benchsuite_plugins.flow.euler3d.geometry import half_thickness

    m = make_mesh("coarse", ni=96, nj=8, n_wing=6, n_cap=2, n_out=4)
    ni, nk = m.X.shape[0] - 1, m.X.shape[2] - 1
    modes = np.zeros((3, ni + 1, nk + 1, 3))
    for d in range(3):
        modes[d, ..., d] = 1.0                              # translations along x, y, z
    c, p_inf = 0.37, 1.0 / (1.4 * 0.81)
    F = generalized_forces(m.X, m.k_tip, np.full((ni, nk), p_inf + c), p_inf, wall_face_modes(modes, m.k_tip))
    area = 2.0 * quad(lambda x: float(half_thickness(np.array([x]))[0]), 0.0, 1.0, limit=200)[0]  # root chord = 1
    assert abs(F[0]) < 1e-13 and abs(F[2]) < 1e-13
    assert F[1] == pytest.approx(-c * area, rel=2e-3)
