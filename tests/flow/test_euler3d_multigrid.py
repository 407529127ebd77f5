"""The FAS multigrid of euler3d (:mod:`benchsuite_plugins.flow.euler3d.multigrid`): where coarsening
stops, the restriction, the trilinear prolongation, the FAS property (the coarse problem reproduces
the fine residual, so a converged fine solution is a fixed point of the cycle), and the free stream
kept through cycles on a deforming grid.

The grids are the small O-H wing grids of ``tests/euler3d_grids.py``, randomly perturbed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from euler3d_grids import deformation, enforce_topology, perturbed, wing_grid

from benchsuite_plugins.flow.euler3d import multigrid as M
from benchsuite_plugins.flow.euler3d.kernels import BDF_SWEPT_WEIGHTS

NI, NJ, NK, K_TIP = 24, 8, 12, 6  # 2304 cells; coarse 12 x 4 x 6, cut from k = 3


def _multigrid(seed=0, levels=2, transparent_wall=False):
    X, kt = wing_grid(NI, NJ, NK, K_TIP, thickness=0.12)
    X = perturbed(X, kt, amp=0.15, seed=seed)
    mg = M.Multigrid3D(X, kt, levels, transparent_wall=transparent_wall)
    mg.set_dissipation(0.5, 1.0 / 32.0, 0.15)
    mg.set_freestream(0.8, math.radians(2.0))
    mg.set_grid(X)
    return mg, X


def _move(mg, X0, amplitudes, dt, order):
    for a in amplitudes:
        mg.move_grid(enforce_topology(X0 + a * deformation(X0), mg.fine.k_tip))
    mg.face_speeds(*BDF_SWEPT_WEIGHTS[order], 1.0 / dt)


def _state(k, seed=3, amp=0.02):
    w = k.Winf.to_numpy()
    k.fill(*w)
    U = k.U.to_numpy()
    rng = np.random.default_rng(seed)
    ii, jj, kk = np.meshgrid(*(np.arange(n) for n in U.shape[:3]), indexing="ij")
    U = U * (1.0 + 0.05 * np.sin(0.5 * ii + 0.3 * jj)[..., None] * np.cos(0.4 * kk)[..., None]
             + amp * rng.standard_normal(U.shape))
    k.U.from_numpy(U)
    return U


def _children_sum(a, n=(NI // 2, NJ // 2, NK // 2)):
    """Sum over the eight fine cells ``(2I + a, 2J + b, 2K + d)`` of each coarse cell, written out."""
    return sum(a[p::2, q::2, r::2] for p in (0, 1) for q in (0, 1) for r in (0, 1)).reshape(*n, -1)


def test_coarsening_keeps_the_topology_and_stops_where_it_must():
    """The coarse mesh's 96 x 28 x 40 cells (cut from k = 24) coarsen twice, to 48 x 14 x 20 (cut
    from 12) and 24 x 7 x 10 (cut from 6): nj = 7 is odd; an odd ``k_tip`` or ``ni / 2`` stops at once."""
    X = np.zeros((97, 29, 41, 3))
    assert M.coarse_grids(X, 24, 5) == [(1, 24), (2, 12), (4, 6)]
    assert M.coarse_grids(X, 24, 2) == [(1, 24), (2, 12)]
    assert M.coarse_grids(X, 23, 5) == [(1, 23)]
    assert M.coarse_grids(np.zeros((99, 29, 41, 3)), 24, 5) == [(1, 24)]  # ni = 98: ni / 2 odd
    mg, X = _multigrid()
    c = mg.levels[1]
    assert (c.ni, c.nj, c.nk, c.k_tip) == (12, 4, 6, 3)
    np.testing.assert_array_equal(c.X.to_numpy(), X[::2, ::2, ::2])


def test_restriction_conserves_and_forcing_reproduces_the_fine_residual():
    """On a perturbed, deforming grid with the BDF2 time term: the restricted state is the fine
    states' volume-weighted mean (so sum V U is conserved), and the coarse problem's residual
    ``R*_c + P_c`` at the restricted state equals the sum of the fine residuals of its eight cells,
    to round-off: the FAS forcing (without it the two differ at the size of the residual)."""
    mg, X0 = _multigrid(seed=1)
    f, c = mg.levels
    _move(mg, X0, [0.2, 0.5], 0.3, 2)
    U = _state(f)
    phi, inv_dt = 1.5, 1.0 / 0.3
    f.Sn.from_numpy(f.vol.to_numpy()[..., None] * U * 1.01)
    f.residual_fused(phi, inv_dt, 0)
    Rf = f.R.to_numpy()
    M._restrict(f, c, phi)
    V = f.vol.to_numpy()[..., None]
    np.testing.assert_allclose(c.U.to_numpy() * _children_sum(V), _children_sum(V * U), rtol=1e-14)
    c.residual_fused(phi, inv_dt, 0)
    unforced = c.R.to_numpy()
    M._forcing(c)
    c.residual_fused(phi, inv_dt, 1)
    target = _children_sum(Rf)
    scale = np.abs(target).max()
    assert np.abs(c.R.to_numpy() - target).max() < 1e-12 * scale
    assert np.abs(unforced - target).max() > 1e-2 * scale


def test_prolongation_is_trilinear_between_cell_centres():
    """A coarse correction linear in the cell indices is reproduced exactly at the fine cells'
    centres away from the boundaries (fine cell ``i``'s centre is at coarse index ``(i - 1/2) / 2``),
    and a constant one everywhere, the boundaries included."""
    mg, _ = _multigrid()
    f, c = mg.levels
    I, J, K = np.meshgrid(*(np.arange(n, dtype=float) for n in (c.ni, c.nj, c.nk)), indexing="ij")
    g = np.stack([1.0 + 0.1 * I - 0.2 * J + 0.3 * K] * 5, axis=-1) * np.array([1.0, 2.0, -1.0, 0.5, 3.0])
    c.Ur.from_numpy(np.zeros((c.ni, c.nj, c.nk, 5)))
    c.U.from_numpy(g)
    f.U.from_numpy(np.zeros((f.ni, f.nj, f.nk, 5)))
    M._prolong(c, f)
    i, j, k = np.meshgrid(*(np.arange(n, dtype=float) for n in (f.ni, f.nj, f.nk)), indexing="ij")
    x, y, z = (i - 0.5) / 2, (j - 0.5) / 2, (k - 0.5) / 2
    want = np.stack([1.0 + 0.1 * x - 0.2 * y + 0.3 * z] * 5, axis=-1) * np.array([1.0, 2.0, -1.0, 0.5, 3.0])
    inner = (slice(1, f.ni - 1), slice(1, f.nj - 1), slice(1, f.nk - 1))
    np.testing.assert_allclose(f.U.to_numpy()[inner], want[inner], rtol=0, atol=1e-14)
    c.U.from_numpy(np.broadcast_to(np.array([1.0, 2.0, -1.0, 0.5, 3.0]), g.shape).copy())
    f.U.from_numpy(np.zeros((f.ni, f.nj, f.nk, 5)))
    M._prolong(c, f)
    np.testing.assert_allclose(f.U.to_numpy(), np.broadcast_to([1.0, 2.0, -1.0, 0.5, 3.0], f.U.shape + (5,)),
                               rtol=0, atol=1e-15)


def _converge(mg, phi, inv_dt, n=600):
    f = mg.fine
    f.begin_pseudo(2.5)
    for _ in range(n):
        r = f.pseudo_iteration(2.5, phi, inv_dt)
    return r


def test_a_converged_solution_is_a_fixed_point_of_the_cycle():
    """The FAS property: converge one BDF1 step of a deforming grid on the fine level alone, then
    run multigrid cycles from it: the coarse corrections are round-off and the fine state stays
    where it was (two- and three-level cycles; the correction, not only the residual, is checked)."""
    mg, X0 = _multigrid(seed=2)
    f = mg.fine
    f.fill(*f.Winf.to_numpy())
    f.new_step(1.0, 0.0, 0.0, 0)
    _move(mg, X0, [0.05], 0.5, 1)
    phi, inv_dt = 1.0, 2.0
    r = _converge(mg, phi, inv_dt)
    assert r < 1e-12
    U = f.U.to_numpy()
    f.begin_pseudo(2.5)
    for _ in range(3):
        mg.cycle(2.5, phi, inv_dt, 1.0)
    assert np.abs(f.U.to_numpy() - U).max() < 1e-11 * np.abs(U).max()
    c = mg.levels[1]
    assert np.abs(c.U.to_numpy() - c.Ur.to_numpy()).max() < 1e-11


def test_cycles_keep_the_free_stream_on_a_deforming_grid():
    """Uniform flow through BDF2 multigrid cycles of a moving, deformed grid (the wall transparent,
    as in the kernels' GCL test) stays uniform to round-off: the fine level's GCL makes its residual
    vanish, and the forcing cancels the coarse levels' own residual of the uniform flow (their time
    term is not their GCL's)."""
    mg, X0 = _multigrid(seed=4, transparent_wall=True)
    f = mg.fine
    w = f.Winf.to_numpy()
    f.fill(*w)
    U = f.U.to_numpy()
    f.new_step(1.0, 0.0, 0.0, 0)
    _move(mg, X0, [0.1], 0.4, 1)
    f.new_step(2.0, -0.5, 0.0, 0)
    _move(mg, X0, [0.25], 0.4, 2)
    f.begin_pseudo(2.5)
    for _ in range(4):
        mg.cycle(2.5, 1.5, 1.0 / 0.4, 1.0)
    assert not mg.take_bad()
    assert np.abs(f.U.to_numpy() - U).max() < 1e-12


@pytest.mark.parametrize("levels", [2])
def test_the_solver_s_cycles_converge_to_the_single_grid_solution(registry, levels):
    """euler3d with ``multigrid`` 2 on a small wing grid, the pseudo-time tolerance tight: the
    generalised forces of two steps of a bending-torsion motion are the single grid's to the
    tolerance (the FAS property through the solver), and each step's residual reached it (without
    the forcing's coarse residual, this and the FAS tests above fail: tried)."""
    from benchsuite.api import RunSetup
    from benchsuite.structure import structure_from_case

    case = registry.case("agard445.6")
    st = structure_from_case(case)
    dt = 2.0 * math.pi / case.flutter_frequency / 50
    out = {}
    for L in (1, levels):
        sol = registry.solver("euler3d")(multigrid=L, pseudo_tol=1e-6, pseudo_max_iter=3000)
        sol.prepare_grid(case, 0.901, ni=32, nj=8, n_wing=6, n_cap=2, n_out=4)
        assert sol.mg.n_levels == L
        sol.start(RunSetup(case=case, structure=st, vstar=0.37, dt=dt, q0=np.zeros(4), qdot0=np.zeros(4)))
        out[L] = np.array([sol.advance(np.array([0.004 * n, 0.002 * n, 0.0, 0.0]), np.zeros(4))
                           for n in range(1, 3)])
        assert all(drop <= 1e-6 for _, drop in sol.step_log)
    np.testing.assert_allclose(out[levels], out[1], rtol=0, atol=1e-6 * np.abs(out[1]).max())
