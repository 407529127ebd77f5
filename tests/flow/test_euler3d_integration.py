"""The euler3d grid generator and the euler3d kernels together (two independent implementations of
the same layout): the kernels accept the generated O-H grid, their volumes are the grid's own
quality volumes, and a uniform stream is an exact solution on it (with the wall made transparent,
the cut, the symmetry plane and the far fields are the only boundaries it meets)."""

from __future__ import annotations

import math

import numpy as np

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
    import pytest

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
