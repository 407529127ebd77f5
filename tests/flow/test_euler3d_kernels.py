"""Tests of the ``euler3d`` kernels (issue 16): the Taichi residual against the numpy reference, the
geometric conservation law through dual-time steps of a deforming grid, the geometry, the wall and
symmetry-plane fluxes of a uniform flow, mirror symmetry, and the pseudo-time stage.

The grids are the small O-H wing grids of ``tests/euler3d_grids.py`` (a few thousand cells, with the
closed tip and the cut past it), randomly perturbed so that no face is planar and no two cells alike.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from euler3d_grids import deformation, enforce_topology, perturbed, wing_grid

from benchsuite_plugins.flow.euler3d.kernels import BDF_COEFFICIENTS, BDF_SWEPT_WEIGHTS, Euler3DKernels
from benchsuite_plugins.flow.euler3d.reference import NumpyResidual3D, face_vectors, gauss_volumes, swept_volumes

NI, NJ, NK, K_TIP = 24, 10, 12, 7  # 2880 cells


def _grid(seed=0, thickness=0.12, nk=NK, k_tip=K_TIP):
    X, kt = wing_grid(NI, NJ, nk, k_tip, thickness=thickness)
    return perturbed(X, kt, amp=0.15, seed=seed), kt


def _state(k, rng, amp=0.03):
    """A non-uniform state about the free stream: smooth variations plus noise."""
    w = k.Winf.to_numpy()
    k.fill(*w)
    U = k.U.to_numpy()
    ii, jj, kk = np.meshgrid(*(np.arange(n) for n in U.shape[:3]), indexing="ij")
    smooth = 0.05 * np.sin(0.5 * ii + 0.3 * jj) * np.cos(0.4 * kk)
    U = U * (1.0 + smooth[..., None] + amp * rng.standard_normal(U.shape))
    U[..., 2] += U[..., 0] * (smooth + amp * rng.standard_normal(smooth.shape))  # a spanwise velocity too
    k.U.from_numpy(U)
    return U


def _move(k, X0, amplitudes, dt, order):
    """Grid at ``X0 + a D(X0)`` for each amplitude in turn; the face speeds of BDF ``order``."""
    for a in amplitudes:
        k.move_grid(enforce_topology(X0 + a * deformation(X0), k.k_tip))
    k.face_speeds(*BDF_SWEPT_WEIGHTS[order], 1.0 / dt)


def _cell_sum(Fi, Fj, Fk):
    """Outward sum over each cell's faces of face quantities stored ``+i, +j, +k``."""
    return Fi - np.roll(Fi, 1, axis=0) + Fj[:, 1:] - Fj[:, :-1] + Fk[:, :, 1:] - Fk[:, :, :-1]


# --------------------------------------------------------------------------------------------
# (a) Taichi == numpy


@pytest.mark.parametrize("transparent, mach", [(False, 0.8), (True, 1.3)])
def test_taichi_residual_matches_numpy_on_a_perturbed_moving_grid(transparent, mach):
    """Residual, geometry and swept volumes of the kernels against the reference, on a randomly
    perturbed, deforming grid (BDF2 face speeds from two moves), a non-uniform state, the time term
    on; subsonic with the slip wall, supersonic (every far-field branch) with the transparent one."""
    X0, kt = _grid(seed=1)
    k = Euler3DKernels(X0, kt, transparent_wall=transparent)
    k.set_dissipation(0.5, 1.0 / 32.0)
    k.set_freestream(mach, math.radians(3.0))
    X1 = enforce_topology(X0 + 0.2 * deformation(X0), kt)
    _move(k, X0, [0.2, 0.5], 0.3, 2)
    X2 = k.X.to_numpy()
    # geometry against the independent numpy forms (Gauss-quadrature volumes)
    for a, b in zip((k.Si, k.Sj, k.Sk), face_vectors(X2)):
        np.testing.assert_allclose(a.to_numpy(), b, rtol=0, atol=1e-14 * np.abs(b).max())
    np.testing.assert_allclose(k.vol.to_numpy(), gauss_volumes(X2), rtol=1e-12)
    for a, b0, b1 in zip((k.dVi, k.dVj, k.dVk), swept_volumes(X1, X2), swept_volumes(X0, X1)):
        a = a.to_numpy()
        np.testing.assert_allclose(a[..., 0], b0, rtol=0, atol=1e-13 * np.abs(b0).max())
        np.testing.assert_allclose(a[..., 1], b1, rtol=0, atol=1e-13 * np.abs(b1).max())
    rng = np.random.default_rng(2)
    U = _state(k, rng)
    Sn = (k.vol.to_numpy()[..., None] * U) * (1.0 + 0.01 * rng.standard_normal(U.shape))
    k.Sn.from_numpy(Sn)
    phi, inv_dt = 1.5, 1.0 / 0.3
    k.residual_fused(phi, inv_dt, 0)
    R_ti = k.R.to_numpy()
    R_np = NumpyResidual3D.from_kernels(k)(U, phi, inv_dt, Sn)
    assert np.abs(k.Vj.to_numpy()).max() > 1e-3  # the faces do move
    assert np.max(np.abs(R_ti - R_np)) <= 1e-12 * np.max(np.abs(R_np))
    k.residual()
    R_np = NumpyResidual3D.from_kernels(k)(U)
    assert np.max(np.abs(k.R.to_numpy() - R_np)) <= 1e-12 * np.max(np.abs(R_np))
    k.face_fluxes()  # the stage's separate face loops sum to the residual's fused passes
    R_faces = _cell_sum(k.Fi.to_numpy(), k.Fj.to_numpy(), k.Fk.to_numpy())
    assert np.max(np.abs(R_faces - k.R.to_numpy())) <= 1e-13 * np.max(np.abs(R_np))


# --------------------------------------------------------------------------------------------
# (b) free stream on a deformed, moving grid (GCL)


def test_free_stream_is_preserved_through_dual_time_steps_of_a_deforming_grid():
    """Uniform flow stays uniform to round-off through BDF1, BDF2 and two BDF3 steps of dual time
    (five pseudo-iterations each) on a randomly perturbed grid that deforms everywhere: at the wall
    (transparent, as in euler2d's test), the cut, the symmetry plane (nodes sliding in it) and both
    far fields; and every cell's swept-volume rates sum to the BDF derivative of its volume."""
    X0, kt = _grid(seed=3)
    k = Euler3DKernels(X0, kt, transparent_wall=True)
    w = k.set_freestream(0.8, math.radians(2.0))
    k.fill(*w)
    U_inf = k.U.to_numpy()
    dt, cfl = 0.25, 2.0
    amps = [0.0, 0.6, -0.4, 0.9, 0.2]
    for n, order in enumerate((1, 2, 3, 3), start=1):
        phi, c1, c2, c3 = BDF_COEFFICIENTS[order]
        k.new_step(c1, c2, c3, int(n > 1))  # no extrapolation from the rest state
        V_hist = [k.vn.to_numpy(), k.vnm1.to_numpy(), k.vnm2.to_numpy()]
        k.move_grid(enforce_topology(X0 + amps[n] * deformation(X0), kt))
        k.face_speeds(*BDF_SWEPT_WEIGHTS[order], 1.0 / dt)
        V = k.vol.to_numpy()
        assert V.min() > 0.0
        gcl = _cell_sum(k.Vi.to_numpy(), k.Vj.to_numpy(), k.Vk.to_numpy())
        dVdt = (phi * V - c1 * V_hist[0] - c2 * V_hist[1] - c3 * V_hist[2]) / dt
        assert np.abs(dVdt).max() > 1e-3  # the cells do change volume
        assert np.max(np.abs(gcl - dVdt)) < 1e-13 * np.abs(dVdt).max() + 1e-15
        k.begin_pseudo(cfl)
        for _ in range(5):
            k.pseudo_iteration(cfl, phi, 1.0 / dt)
        k.residual_fused(phi, 1.0 / dt, 0)
        assert np.max(np.abs(k.R.to_numpy())) < 1e-12 * np.max(np.abs(k.Sn.to_numpy())) / dt
    assert not k.take_bad()
    assert np.max(np.abs(k.U.to_numpy() - U_inf)) < 1e-12


# --------------------------------------------------------------------------------------------
# (c) geometry


def test_faces_close_every_cell_and_volumes_fill_the_domain():
    """The six face vectors of every cell sum to zero; volumes are positive and sum to the domain's
    volume: a prismatic wing (constant elliptic polygon section, no cut) inside the prism of the far-
    field polygon, between the planes y = 0 and y = B, interior nodes perturbed (shoelace areas)."""
    B = 4.0
    X, _ = wing_grid(NI, NJ, NK, NK, thickness=0.12, B=B, prism=True)
    assert np.array_equal(X[:, 0, 0, ::2], X[:, 0, -1, ::2])  # a prism: the section is the same at every k
    Xp = perturbed(X, NK, amp=0.2, seed=5)
    Xp[:, 0], Xp[:, -1], Xp[:, :, 0], Xp[:, :, -1] = X[:, 0], X[:, -1], X[:, :, 0], X[:, :, -1]
    k = Euler3DKernels(Xp, NK)
    V = k.vol.to_numpy()

    def shoelace(P):
        x, z = P[:-1, 0], P[:-1, 2]  # i runs counter-clockwise in (x, z)
        return 0.5 * np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)

    domain = B * (shoelace(X[:, -1, 0]) - shoelace(X[:, 0, 0]))
    assert V.min() > 0.0
    assert V.sum() == pytest.approx(domain, rel=1e-13)
    for Xg, kt in ((Xp, NK), _grid(seed=6)):
        k = Euler3DKernels(Xg, kt)
        Si, Sj, Sk = k.Si.to_numpy(), k.Sj.to_numpy(), k.Sk.to_numpy()
        closure = _cell_sum(Si, Sj, Sk)
        scale = np.maximum(np.linalg.norm(Si, axis=-1), np.linalg.norm(np.roll(Si, 1, axis=0), axis=-1))
        assert np.max(np.linalg.norm(closure, axis=-1) / scale) < 1e-13
        assert k.vol.to_numpy().min() > 0.0


def test_swept_volumes_sum_to_each_cells_change_of_volume():
    """The identity behind the GCL (geometry notes), for a large random motion of every node."""
    X0, kt = _grid(seed=7)
    X1 = enforce_topology(X0 + 1.5 * deformation(X0), kt)
    k = Euler3DKernels(X0, kt)
    V0 = k.vol.to_numpy()
    k.move_grid(X1)
    dV = _cell_sum(k.dVi.to_numpy()[..., 0], k.dVj.to_numpy()[..., 0], k.dVk.to_numpy()[..., 0])
    change = k.vol.to_numpy() - V0
    assert np.max(np.abs(dV - change)) < 1e-13 * np.abs(V0).max()
    assert np.abs(change).max() > 1e-3 * np.abs(V0).max()


# --------------------------------------------------------------------------------------------
# (d) a uniform flow parallel to a flat wall and the symmetry plane


@pytest.mark.parametrize("sliding", [False, True])
def test_uniform_flow_along_a_flat_wall_and_symmetry_plane_is_an_exact_solution(sliding):
    """A flat-plate wing (zero thickness: the wall is the plane z = 0, then the cut past the tip) in
    a uniform flow along x: no mass or energy crosses the wall or the symmetry plane and every
    residual, the wall cells' and the symmetry plane's included, is round-off; also with the grid
    sliding along the plate (the wall moves in its own plane, the far field with it)."""
    X0, kt = _grid(seed=8, thickness=0.0)
    X0[:, 0, :, 2] = 0.0  # the perturbed plate flat again
    X0 = enforce_topology(X0, kt)
    k = Euler3DKernels(X0, kt)
    w = k.set_freestream(0.7, 0.0)
    k.set_dissipation(0.5, 1.0 / 32.0)
    if sliding:
        k.move_grid(X0 + np.array([0.05, 0.0, 0.0]))
        k.face_speeds(*BDF_SWEPT_WEIGHTS[1], 1.0 / 0.1)
        assert np.abs(k.Vj.to_numpy()[:, -1]).max() > 1e-2  # the far field moves
    k.fill(*w)
    k.residual()
    R = k.R.to_numpy()
    k.face_fluxes()
    Fj, Fk = k.Fj.to_numpy(), k.Fk.to_numpy()
    scale = np.abs(Fj[:, 1:-1]).max()
    assert np.abs(Fj[:, 0, :kt, [0, 4]]).max() == 0.0  # the wall: pressure only
    assert np.abs(Fk[:, :, 0, [0, 4]]).max() < 1e-15 * scale  # the symmetry plane likewise
    assert np.max(np.abs(R)) < 1e-13 * scale


# --------------------------------------------------------------------------------------------
# (e) mirror symmetry


def _mirror_grid(X):
    """The full-span grid: ``X`` and its mirror image in y = 0, k' = nk + k and nk - k."""
    nk = X.shape[2] - 1
    M = X[:, :, ::-1].copy()
    M[..., 1] *= -1.0
    return np.concatenate([M[:, :, :-1], X], axis=2), nk


def _mirror_state(U):
    M = U[:, :, ::-1].copy()
    M[..., 2] *= -1.0
    return np.concatenate([M, U], axis=2)


def test_symmetry_plane_is_the_mirror_image_of_the_full_span():
    """On a half-span grid with a non-uniform state and moving faces, the residual with the symmetry
    plane is that of the same cells in the full-span grid mirrored about y = 0 (where y = 0 is an
    interior face) with the mirrored state; and the full span's residual of a symmetric state is
    symmetric (the cells whose own boundaries match: those of the wall, away from the full grid's far
    end)."""
    X0, kt = _grid(seed=9)
    X1 = enforce_topology(X0 + 0.4 * deformation(X0), kt)
    half = Euler3DKernels(X0, kt)
    F0, nk = _mirror_grid(X0)
    F0[:, :, 0, 1] = F0[:, :, 0, 1].min()  # the full span's far end is a symmetry plane too: flat
    full = Euler3DKernels(F0, nk + kt)
    half.move_grid(X1)
    F1 = _mirror_grid(X1)[0]
    F1[:, :, 0, 1] = F0[0, 0, 0, 1]  # the full span's far end (a symmetry plane too) kept flat
    full.move_grid(F1)
    for k in (half, full):
        k.face_speeds(*BDF_SWEPT_WEIGHTS[1], 1.0 / 0.2)
        k.set_freestream(0.85, math.radians(2.0))
    U = _state(half, np.random.default_rng(10))
    full.U.from_numpy(_mirror_state(U))
    half.residual()
    full.residual()
    Rh, Rf = half.R.to_numpy(), full.R.to_numpy()
    scale = np.abs(Rh).max()
    assert np.max(np.abs(Rf[:, :, nk:] - Rh)) < 1e-12 * scale
    m = min(kt, nk - 2)
    Rm = _mirror_state(Rf[:, :, nk:nk + m])[:, :, :m]  # mirror images of the cells k < m ...
    assert np.max(np.abs(Rf[:, :, nk - m:nk] - Rm)) < 1e-12 * scale  # ... are the cells -1 .. -m


# --------------------------------------------------------------------------------------------
# the pseudo-time stage


def test_stage_is_the_point_implicit_update_of_the_unsteady_residual():
    """A first Runge-Kutta stage (dissipation afresh) against the scheme written out with the numpy
    residual: ``U = U0 - alpha dtau / V / (1 + alpha phi dtau / dt) * R*(U0)``; its returned sum is
    ``sum (R*_rho / V)^2``, and the new ``dtau`` is ``CFL V / sum of the spectral radii``."""
    X0, kt = _grid(seed=11)
    k = Euler3DKernels(X0, kt)
    _move(k, X0, [0.3], 0.2, 1)
    k.set_freestream(0.8, 0.02)
    rng = np.random.default_rng(12)
    U = _state(k, rng, amp=0.01)
    V = k.vol.to_numpy()
    Sn = V[..., None] * U * (1.0 + 0.01 * rng.standard_normal(U.shape))
    k.Sn.from_numpy(Sn)
    cfl, alpha, phi, inv_dt = 2.0, 0.25, 1.0, 5.0
    k.begin_pseudo(cfl)
    dtau = k.dtau.to_numpy()
    r = NumpyResidual3D.from_kernels(k)(U, phi, inv_dt, Sn)
    a = alpha / (1.0 + alpha * phi * dtau * inv_dt)
    expected = U - (a * dtau / V)[..., None] * r
    ssq = k.stage(alpha, 1.0, phi, inv_dt, 0, cfl, 0, 0)
    change = np.abs(expected - U).max()
    assert change > 1e-4
    assert np.abs(k.U.to_numpy() - expected).max() < 1e-12 * change
    assert ssq == pytest.approx(np.sum((r[..., 0] / V) ** 2), rel=1e-11)
    # the pseudo-time step from the spectral radii of the mean faces
    Wq = U[..., 1:4] / U[..., :1]
    p = 0.4 * (U[..., 4] - 0.5 * np.sum(U[..., 1:4] * Wq, axis=-1))
    c = np.sqrt(1.4 * p / U[..., 0])
    lam = 0.0
    for S, Vg, ax in ((k.Si, k.Vi, 0), (k.Sj, k.Vj, 1), (k.Sk, k.Vk, 2)):
        S, Vg = S.to_numpy(), Vg.to_numpy()
        if ax == 0:
            Sm, Vm = 0.5 * (S + np.roll(S, 1, axis=0)), 0.5 * (Vg + np.roll(Vg, 1, axis=0))
        else:
            lo, hi = [slice(None)] * 3, [slice(None)] * 3
            lo[ax], hi[ax] = slice(0, -1), slice(1, None)
            Sm, Vm = 0.5 * (S[tuple(lo)] + S[tuple(hi)]), 0.5 * (Vg[tuple(lo)] + Vg[tuple(hi)])
        lam = lam + np.abs(np.sum(Wq * Sm, axis=-1) - Vm) + c * np.linalg.norm(Sm, axis=-1)
    np.testing.assert_allclose(dtau, cfl * V / lam, rtol=1e-12)


def _line_operator(x, eps, axis):
    """``(1 - eps delta^2) x`` along ``axis`` with the ends' ``1 + eps`` (the smoothing's matrix)."""
    x = np.moveaxis(x, axis, 0)
    y = (1.0 + 2.0 * eps) * x
    y[0] -= eps * x[0]
    y[-1] -= eps * x[-1]
    y[1:] -= eps * x[:-1]
    y[:-1] -= eps * x[1:]
    return np.moveaxis(y, 0, axis)


def test_residual_smoothing_solves_the_three_line_systems():
    """A stage with implicit residual smoothing applies ``a x`` with
    ``(1 - e_i d_i^2)(1 - e_j d_j^2)(1 - e_k d_k^2) x = dtau R* / V`` (Jameson & Baker), each line
    cut at its ends (the i lines at the seam): the product of the three tridiagonal operators,
    applied here in numpy, gives back the unsmoothed update; and switched off it is the plain stage."""
    X0, kt = _grid(seed=13)
    k = Euler3DKernels(X0, kt)
    k.set_freestream(0.8, 0.02)
    rng = np.random.default_rng(14)
    U = _state(k, rng, amp=0.01)
    cfl, alpha = 2.0, 0.25
    k.begin_pseudo(cfl)
    dtau, V = k.dtau.to_numpy(), k.vol.to_numpy()
    r = NumpyResidual3D.from_kernels(k)(U, 0.0, 0.0, np.zeros_like(U))
    b = (dtau / V)[..., None] * r
    eps = (0.6, 0.8, 0.5)
    k.set_smoothing(*eps)
    k.stage(alpha, 1.0, 0.0, 0.0, 0, cfl, 1, 0)
    x = (U - k.U.to_numpy()) / alpha
    back = x
    for axis, e in enumerate(eps):
        back = _line_operator(back, e, axis)
    assert np.abs(x - b).max() > 0.05 * np.abs(b).max()        # it did smooth
    assert np.abs(back - b).max() < 1e-11 * np.abs(b).max()
    k.set_smoothing(0.0, 0.0, 0.0)
    _state(k, np.random.default_rng(14), amp=0.01)
    k.begin_pseudo(cfl)
    k.stage(alpha, 1.0, 0.0, 0.0, 0, cfl, 0, 0)
    np.testing.assert_allclose((U - k.U.to_numpy()) / alpha, b, rtol=0, atol=1e-12 * np.abs(b).max())


def test_bad_grids_are_refused():
    X, kt = wing_grid(NI, NJ, NK, K_TIP)
    with pytest.raises(ValueError, match="periodic"):
        Euler3DKernels(X[:-1], kt)
    with pytest.raises(ValueError, match="k_tip"):
        Euler3DKernels(X, NK + 1)
    with pytest.raises(ValueError, match="shape"):
        Euler3DKernels(X[..., :2], kt)
    bad = X.copy()
    bad[3, 0, -1, 0] += 1e-9  # an upper node of the cut off its lower partner
    with pytest.raises(ValueError, match="cut"):
        Euler3DKernels(bad, kt)
    bad = X.copy()
    bad[5, 4, 0, 1] = 1e-9
    with pytest.raises(ValueError, match="symmetry plane"):
        Euler3DKernels(bad, kt)
    k = Euler3DKernels(X, kt)
    with pytest.raises(ValueError, match="symmetry plane"):
        k.move_grid(bad)


def test_parallel_kernels_equal_serial_kernels():
    """The residual's runs of i planes on the thread pool (one task per thread, each with its carried
    faces) and the parallel stage loops give the serial (calling-thread) kernels' results."""
    X0, kt = _grid(seed=13)
    out = []
    for serial in (True, False):
        k = Euler3DKernels(X0, kt, serial=serial)
        _move(k, X0, [0.3], 0.2, 1)
        k.set_freestream(0.8, 0.02)
        U = _state(k, np.random.default_rng(14), amp=0.005)
        k.Sn.from_numpy(k.vol.to_numpy()[..., None] * U)
        k.residual()
        R = k.R.to_numpy()
        k.begin_pseudo(2.0)
        norms = [k.pseudo_iteration(2.0, 1.0, 5.0) for _ in range(2)]
        out.append((R, np.array(norms), k.U.to_numpy()))
    assert np.max(np.abs(out[0][0] - out[1][0])) <= 1e-14 * np.max(np.abs(out[0][0]))
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=1e-12)
    assert np.max(np.abs(out[0][2] - out[1][2])) < 1e-13
