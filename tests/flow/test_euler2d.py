"""Tests of the ``euler2d`` flow solver: mesh, residual, invariants, plugin interface, validation.

Reference values (pinned with their sources):

* NACA 0012, M = 0.8, alpha = 1.25 deg, inviscid (AGARD-AR-211, 1985, test case 1):
  Vassberg & Jameson, "In pursuit of grid convergence for two-dimensional Euler solutions",
  J. Aircraft 47(4), 2010, grid-converged FLO82: cl = 0.3513, cd = 0.02257; the AR-211 participants
  (e.g. Pulliam & Barton, AIAA 85-0018) give cl 0.34-0.37, cd 0.022-0.024.
* AGARD CT5 (Landon, AGARD-R-702, 1982, data set 3): NACA 0012 pitching about the quarter chord,
  M = 0.755, alpha0 = 0.016 deg, alpha1 = 2.51 deg, k = omega c / (2 U) = 0.0814.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from benchsuite.api import BenchsuiteError, Case, RunSetup, SettingsError
from benchsuite.structure import typical_section
from benchsuite_plugins.flow.euler2d import mesh as meshmod
from benchsuite_plugins.flow.euler2d.solver import Euler2D, FlowDivergedError, benchsuite_flow_solvers

# --------------------------------------------------------------------------------------------
# helpers


def section_case(airfoil="naca64a010", a=-2.0, mach=0.8):
    return Case(name="test-section", structure=dict(kind="typical-section", a=a, x_alpha=1.8, r_alpha2=3.48,
                                                    omega_ratio=1.0, mu=60.0),
                mach=mach, default_solver="euler2d", vstar=0.81, airfoil=airfoil)


def run_setup(case, vstar=0.81, dt=0.1, q0=(0.0, 0.0), qdot0=(0.0, 0.0)):
    st = typical_section(**{k: case.structure[k] for k in ("a", "x_alpha", "r_alpha2", "omega_ratio", "mu")})
    return RunSetup(case=case, structure=st, vstar=vstar, dt=dt, q0=np.array(q0, float), qdot0=np.array(qdot0, float))


@pytest.fixture(scope="module")
def short_solver():
    """A NACA 64A010 solver at Mach 0.8 with a short (uncached) steady state: cheap, for interface tests."""
    s = Euler2D(steady_drop=1e-2, steady_cache=False, pseudo_max_iter=8)
    s.prepare(section_case(), 0.8)
    return s


# --------------------------------------------------------------------------------------------
# mesh


@pytest.mark.parametrize("airfoil", ["naca0012", "naca64a010"])
def test_mesh_quality_coarse(airfoil):
    m = meshmod.make_mesh(airfoil, "coarse")
    q = meshmod.mesh_quality(m)
    assert q["n_cells"] == 160 * 80  # ~10^4 cells
    assert q["min_area"] > 0.0
    assert q["max_skewness"] < 0.35  # |cos| of the i-j angle: >= 70 deg everywhere
    assert q["max_wall_skewness"] < 0.25
    assert q["wall_spacing"] == pytest.approx(3e-3, rel=0.02)
    assert q["far_field_distance"] >= 99.0
    assert q["max_area_ratio_i"] < 2.0  # smooth around the section (the trailing-edge cells the worst)


def test_quality_extremes_name_the_cells_that_set_the_quality():
    m = meshmod.make_mesh("naca0012", "coarse")
    q, f, where = meshmod.mesh_quality(m), meshmod.quality_fields(m), meshmod.quality_extremes(m)
    for name, field in (("min_area", "area"), ("max_skewness", "cos"), ("max_aspect_ratio", "aspect"),
                        ("max_area_ratio", "ratio_j"), ("max_area_ratio_i", "ratio_i")):
        i, j, x, y = where[name]
        assert f[field][i, j] == q[name]
        assert (x, y) == tuple(m.geometry()["centre"][i, j])
    i, j, x, y = where["min_area"]  # the thinnest cell is a wall cell at the closed trailing edge
    assert j == 0 and i in (0, 1, 2, m.ni - 3, m.ni - 2, m.ni - 1) and x == pytest.approx(1.0, abs=0.01)
    # the area ratios are those of neighbours: a cell whose area doubles its j neighbour's reads 2
    a = f["area"]
    assert f["ratio_j"][5, 3] == pytest.approx(max(a[5, 4] / a[5, 3], a[5, 3] / a[5, 4]))
    assert f["ratio_i"][5, 3] == pytest.approx(max(a[4, 3] / a[5, 3], a[5, 3] / a[4, 3]))
    assert f["ratio_i"][0, 3] == pytest.approx(max(a[-1, 3] / a[0, 3], a[0, 3] / a[-1, 3]))  # periodic in i


def test_mesh_report_tabulates_the_quality_of_each_mesh(tmp_path):
    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler2d.studies import mesh_quality

    summary, ctx = run_study(mesh_quality.STUDY, tmp_path, {"levels": "coarse"}, command="test mesh", quiet=True)
    out = tmp_path / "meshes" / "euler2d"
    assert {p.name for p in out.iterdir()} == {"report.md", "quality.csv", "mesh.png", "units"}
    assert len(list((out / "units" / "mesh-quality").glob("*.json"))) == 2 and ctx.computed == 2
    md = (out / "report.md").read_text()
    assert "- Produced by: `test mesh`" in md and "- Git commit:" in md and "- Machine:" in md
    assert "Every cell has a positive area." in md
    assert md.count("| coarse | 160 x 80 = 12800 |") == 2
    q = meshmod.mesh_quality(meshmod.make_mesh("naca64a010", "coarse"))
    skew = 90.0 - math.degrees(math.acos(q["max_skewness"]))
    assert f"| naca64a010 | coarse | 160 x 80 = 12800 | {q['wall_spacing']:.2e} | {q['min_area']:.2e} | {skew:.1f} |" in md
    table = np.genfromtxt(out / "quality.csv", delimiter=",", names=True, dtype=None, encoding=None)
    assert list(table["airfoil"]) == ["naca0012", "naca64a010"]
    assert table["max_aspect_ratio"][1] == pytest.approx(q["max_aspect_ratio"], rel=1e-9)
    assert summary["meshes"][1]["max_aspect_ratio"] == q["max_aspect_ratio"]
    where = meshmod.quality_extremes(meshmod.make_mesh("naca64a010", "coarse"))
    unit = mesh_quality.mesh_quality_unit("naca64a010", "coarse")
    assert unit["where"] == {k: list(v) for k, v in where.items()}


def test_mesh_levels_refine():
    cells = [meshmod.make_mesh("naca0012", lv).n_cells for lv in ("coarse", "medium", "fine")]
    assert cells == [12800, 51200, 204800]
    for lv in ("medium", "fine"):
        assert meshmod.mesh_quality(meshmod.make_mesh("naca0012", lv))["min_area"] > 0.0


def test_far_field_radius_moves_only_the_outer_boundary():
    """``far_field`` reaches the boundary with the level's layers and wall spacing: the wall and its
    first layer are unchanged, the outer circle sits at the radius, and 100 chords is the level's own
    mesh (the same points, so the same steady-state cache key)."""
    base = meshmod.make_mesh("naca0012", "coarse")
    far = meshmod.make_mesh("naca0012", "coarse", far_field=400.0)
    assert far.digest() != base.digest() and meshmod.make_mesh("naca0012", "coarse", 100.0).digest() == base.digest()
    np.testing.assert_array_equal(far.points[:, 0], base.points[:, 0])
    np.testing.assert_allclose(far.points[:, 1], base.points[:, 1], atol=1e-12)
    r = np.linalg.norm(far.points[:, -1] - np.array([0.5, 0.0]), axis=-1)
    assert r == pytest.approx(400.0, rel=1e-9)
    q = meshmod.mesh_quality(far)
    assert q["min_area"] > 0.0 and q["far_field_distance"] >= 399.0 and far.far_field == 400.0
    with pytest.raises(BenchsuiteError, match="far field"):
        meshmod.make_mesh("naca0012", "coarse", far_field=2.0)


def test_grid_order_and_far_field_extrapolation_recover_their_models():
    """Exact on their own error models: ``f = f* + c h^p`` on grids halved in turn (the steady report's
    use of the sweep's estimator, cells a chord for steps a period), ``f = f* - b / R``."""
    from benchsuite.convergence import difference_order
    from benchsuite_plugins.flow.euler2d.studies.steady import far_field_extrapolation

    f = [0.35 + 0.004 * h**1.7 for h in (1.0, 0.5, 0.25)]
    p, f_inf = difference_order([1, 2, 4], f)
    assert p == pytest.approx(1.7, rel=1e-9) and f_inf == pytest.approx(0.35, rel=1e-12)
    assert difference_order([1, 2, 4], [0.35, 0.36, 0.355]) == (None, None)  # not monotone: no order
    assert far_field_extrapolation(100.0, 0.3513 - 0.44 / 100.0, 200.0, 0.3513 - 0.44 / 200.0) == pytest.approx(0.3513)


def test_section_thickness():
    x = np.linspace(0.0, 1.0, 2001)
    t12 = 2 * meshmod.half_thickness("naca0012", x)
    assert t12.max() == pytest.approx(0.12, abs=2e-4) and x[t12.argmax()] == pytest.approx(0.30, abs=0.01)
    t10 = 2 * meshmod.half_thickness("naca64a010", x)
    assert t10.max() == pytest.approx(0.10, abs=2e-4) and x[t10.argmax()] == pytest.approx(0.40, abs=0.02)
    assert t10[-1] == pytest.approx(0.0, abs=1e-12) and t12[-1] == pytest.approx(0.0, abs=1e-12)
    # NACA 64A010 table (Abbott & von Doenhoff App. I): y = 3.199 % at x = 10 %, 2.103 % at 80 %
    assert meshmod.half_thickness("naca64a010", np.array([0.1, 0.8])) == pytest.approx(
        [0.03199 - 0.000021, 0.02103 - 0.000168], abs=2e-6)


def test_unknown_airfoil_and_level():
    with pytest.raises(BenchsuiteError, match="unknown airfoil"):
        meshmod.make_mesh("clarky")
    with pytest.raises(BenchsuiteError, match="unknown mesh level"):
        meshmod.make_mesh("naca0012", "huge")
    with pytest.raises(SettingsError):
        Euler2D(mesh="huge")


# --------------------------------------------------------------------------------------------
# residual: Taichi kernels == numpy reference; free-stream preservation (GCL)


@pytest.mark.parametrize("transparent", [False, True])
def test_taichi_residual_matches_numpy(transparent):
    from benchsuite_plugins.flow.euler2d.kernels import EulerKernels
    from benchsuite_plugins.flow.euler2d.reference import NumpyResidual

    m = meshmod.make_mesh("naca0012", "coarse")
    k = EulerKernels(m, transparent_wall=transparent)
    k.set_dissipation(0.5, 1.0 / 32.0)
    k.set_freestream(0.8, math.radians(1.25))
    k.set_motion(0.05, 0.3, (0.01, -0.2), 0.25)
    k.fill(1.0, math.cos(0.02), math.sin(0.02), 1.0 / (1.4 * 0.64))
    rng = np.random.default_rng(1)
    U = k.U.to_numpy() * (1.0 + 0.02 * rng.standard_normal((m.ni, m.nj, 4)))
    k.U.from_numpy(U)
    k.residual()
    R_ti = k.R.to_numpy()
    R_np = NumpyResidual(k, 0.5, 1.0 / 32.0)(U)
    assert np.max(np.abs(R_ti - R_np)) <= 1e-12 * np.max(np.abs(R_np))


def test_rigid_motion_face_velocities_close_every_cell():
    from benchsuite_plugins.flow.euler2d.kernels import EulerKernels

    m = meshmod.make_mesh("naca64a010", "coarse")
    k = EulerKernels(m)
    k.set_motion(0.3, 0.7, (0.2, -0.4), -0.5)
    Vi, Vj = k.Vi.to_numpy(), k.Vj.to_numpy()
    div = Vi - np.roll(Vi, 1, axis=0) + Vj[:, 1:] - Vj[:, :-1]
    scale = np.maximum(np.abs(Vi) + np.abs(np.roll(Vi, 1, axis=0)), np.abs(Vj[:, 1:]) + np.abs(Vj[:, :-1]))
    assert np.max(np.abs(div) / scale) < 1e-13  # round-off of the face fluxes of the cell


@pytest.mark.parametrize("time_order", [2, 3])
def test_uniform_flow_stays_uniform_on_pitching_plunging_mesh(time_order):
    """Free-stream preservation (GCL) through full dual-time steps (two-level multigrid cycles) of a
    moving grid: BDF2, and BDF3 with its trapezoidal and BDF2 start (the trapezoidal step's source
    holds the residual of the previous grid position, zero for a uniform flow)."""
    s = Euler2D(steady_cache=False, pseudo_max_iter=6, pseudo_tol=0.5, multigrid=2, time_order=time_order)
    case = section_case("naca0012", a=-0.5, mach=0.8)
    s._setup(meshmod.make_mesh("naca0012", "coarse"), 0.8, transparent_wall=True)
    k = s.kernels
    k.fill(*s.Winf)
    s._steady_U = k.U.to_numpy()
    U_inf = s._steady_U.copy()
    run = run_setup(case, dt=0.2, qdot0=(0.05, 0.02))
    s.start(run)
    for n in range(1, 5):  # large pitch and plunge with rates
        tau = n * run.dt
        s.advance(np.array([0.3 * math.sin(tau), 0.2 * math.sin(2 * tau)]),
                  np.array([0.3 * math.cos(tau), 0.4 * math.cos(2 * tau)]))
    err = np.max(np.abs(k.U.to_numpy() - U_inf))
    assert err < 1e-12


# --------------------------------------------------------------------------------------------
# multigrid: conservative restriction, the FAS forcing, exact prolongation of constants, and the
# serial (coarse-level) kernels equal to the parallel ones


def _random_state(k, rng, amp=0.02):
    k.fill(1.0, math.cos(0.02), math.sin(0.02), 1.0 / (1.4 * 0.64))
    U = k.U.to_numpy() * (1.0 + amp * rng.standard_normal((k.ni, k.nj, 4)))
    k.U.from_numpy(U)
    return U


@pytest.fixture(scope="module")
def two_levels():
    from benchsuite_plugins.flow.euler2d.multigrid import Multigrid

    mg = Multigrid(meshmod.make_mesh("naca0012", "coarse"), levels=2)
    mg.set_dissipation(0.5, 1.0 / 32.0, 0.15)
    mg.set_smoothing(0.8, 0.0)
    mg.set_freestream(0.8, math.radians(1.25))
    mg.set_motion(0.05, 0.3, (0.01, -0.2), 0.25)
    return mg


def test_multigrid_restriction_conserves_and_forcing_is_fas(two_levels):
    """``sum A_c U_c = sum A_f U_f`` and ``R*_c(U_c^(0)) + P_c = sum R*_f`` (Jameson 1983): the coarse
    problem's solution at the restricted state is the restricted fine residual, to round-off."""
    from benchsuite_plugins.flow.euler2d.multigrid import _descend

    f, c = two_levels.levels
    rng = np.random.default_rng(3)
    U = _random_state(f, rng)
    f.Sn.from_numpy(U * (1.0 + 0.01 * rng.standard_normal(U.shape)))
    two_levels.restrict_source()
    phi, inv_dt = 1.5, 0.8
    _descend(f, c, phi, inv_dt, 0, 3.0)
    Af, Ac = f.area.to_numpy(), c.area.to_numpy()
    np.testing.assert_allclose(np.einsum("ij,ijk->k", Ac, c.U.to_numpy()), np.einsum("ij,ijk->k", Af, U), rtol=1e-13)
    Rf = f.R.to_numpy()
    Rsum = Rf.reshape(c.ni, 2, c.nj, 2, 4).sum(axis=(1, 3))
    c.residual_fused(phi, inv_dt, 1)  # R*_c(U_c^(0)) + P_c
    assert np.max(np.abs(c.R.to_numpy() - Rsum)) <= 1e-12 * np.max(np.abs(Rsum))


def test_multigrid_prolongs_a_constant_correction_exactly(two_levels):
    from benchsuite_plugins.flow.euler2d.multigrid import _prolong

    f, c = two_levels.levels
    U = _random_state(f, np.random.default_rng(4))
    Ur = c.U.to_numpy()
    c.Ur.from_numpy(Ur)
    dU = np.array([1e-3, -2e-3, 3e-3, 4e-3])
    c.U.from_numpy(Ur + dU)
    _prolong(c, f, 6.0)
    np.testing.assert_allclose(f.U.to_numpy() - U, np.broadcast_to(dU, U.shape), rtol=0, atol=1e-15)


def test_serial_kernels_equal_parallel_kernels():
    """A coarse level's one-launch serial iteration gives the parallel stage kernels' result."""
    from benchsuite_plugins.flow.euler2d.kernels import EulerKernels

    m = meshmod.make_mesh("naca0012", "coarse")
    mc = meshmod.Mesh(airfoil=m.airfoil, level="c", points=np.ascontiguousarray(m.points[::4, ::4]),
                      far_field=m.far_field)
    out = []
    for serial in (True, False):
        k = EulerKernels(mc, serial=serial)
        k.set_dissipation(0.5, 1.0 / 32.0, 0.1)
        k.set_smoothing(0.5, 0.5)
        k.set_freestream(0.8, 0.01)
        k.set_motion(0.01, 0.02, (0.0, -0.01), -0.5)
        U = _random_state(k, np.random.default_rng(5), amp=0.002)
        k.Sn.from_numpy(U)
        k.P.from_numpy(1e-4 * np.random.default_rng(6).standard_normal(U.shape))
        k.begin_pseudo(4.0)
        norms = [k.pseudo_iteration(4.0, 1.5, 0.7, forced=True) for _ in range(3)]
        out.append((np.array(norms), k.U.to_numpy()))
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=1e-12)
    assert np.max(np.abs(out[0][1] - out[1][1])) < 1e-13


@pytest.mark.parametrize("serial", [True, False])
def test_stage_is_the_smoothed_update_of_the_unsteady_residual(serial):
    """A first Runge-Kutta stage (beta = 1: dissipation evaluated afresh) against the scheme written
    out (module notes of ``kernels``): ``r = R*(U) + P`` from the stand-alone residual (itself checked
    against numpy), scaled by ``dtau / A``, smoothed by the two constant-coefficient tridiagonal
    systems ``(1 - eps_i d_i^2)(1 - eps_j d_j^2)`` (ends ``1 + eps``: the i line cut at the wake),
    solved here densely by numpy, and the point-implicit update
    ``U = U0 - alpha / (1 + alpha phi dtau / dt) * r``.  The stage's returned sum is ``sum (r_rho / A)^2``."""
    from benchsuite_plugins.flow.euler2d.kernels import EulerKernels

    m = meshmod.make_mesh("naca0012", "coarse")
    mc = meshmod.Mesh(airfoil=m.airfoil, level="c", points=np.ascontiguousarray(m.points[::4, ::4]),
                      far_field=m.far_field)
    k = EulerKernels(mc, serial=serial)
    eps_i, eps_j, cfl, alpha, phi, inv_dt = 0.7, 0.4, 4.0, 0.25, 1.5, 0.7
    k.set_dissipation(0.5, 1.0 / 32.0, 0.02)
    k.set_smoothing(eps_i, eps_j)
    k.set_freestream(0.8, 0.01)
    k.set_motion(0.01, 0.02, (0.0, -0.01), -0.5)
    rng = np.random.default_rng(11)
    U = _random_state(k, rng, amp=0.01)
    k.Sn.from_numpy(U * (1.0 + 0.01 * rng.standard_normal(U.shape)))
    k.P.from_numpy(1e-3 * rng.standard_normal(U.shape))
    k.begin_pseudo(cfl)
    dtau = k.dtau.to_numpy()
    A = k.area.to_numpy()
    k.residual_fused(phi, inv_dt, 1)
    r = k.R.to_numpy()
    k.primitives(0, 0.0)

    def tridiagonal(n, eps):
        T = np.diag(np.full(n, 1.0 + 2.0 * eps)) - eps * (np.eye(n, k=1) + np.eye(n, k=-1))
        T[0, 0] = T[-1, -1] = 1.0 + eps
        return T

    dU = (dtau / A)[..., None] * r
    y = np.linalg.solve(tridiagonal(k.ni, eps_i), dU.reshape(k.ni, -1)).reshape(dU.shape)
    x = np.linalg.solve(tridiagonal(k.nj, eps_j), y.transpose(1, 0, 2).reshape(k.nj, -1))
    x = x.reshape(k.nj, k.ni, 4).transpose(1, 0, 2)
    a = alpha / (1.0 + alpha * phi * dtau * inv_dt)
    expected = U - a[..., None] * x
    ssq = k.stage(alpha, 1.0, phi, inv_dt, 1, 0, cfl, 1, 1)
    change = np.abs(expected - U).max()
    assert change > 1e-4  # the stage moves the state
    assert np.abs(k.U.to_numpy() - expected).max() < 1e-12 * change + 1e-15
    assert ssq == pytest.approx(np.sum((r[..., 0] / A) ** 2), rel=1e-12)


# --------------------------------------------------------------------------------------------
# plugin interface


def test_hook_registers_solver():
    assert benchsuite_flow_solvers() == [Euler2D]
    assert Euler2D.name == "euler2d"


def test_bad_input_raises():
    s = Euler2D(steady_cache=False)
    with pytest.raises(BenchsuiteError, match="Mach"):
        s.prepare(section_case(), 2.0)
    with pytest.raises(BenchsuiteError, match="unknown airfoil"):
        s.prepare(section_case(airfoil="clarky"), 0.8)
    with pytest.raises(BenchsuiteError, match="airfoil"):
        s.prepare(section_case(airfoil=None), 0.8)
    with pytest.raises(BenchsuiteError):
        Euler2D(cfl=-1.0)


def test_symmetric_section_at_zero_angle_has_zero_lift(short_solver):
    c = short_solver.coefficients()
    assert abs(c["cl"]) < 1e-10 and abs(c["cm"]) < 1e-10
    F0 = short_solver.start(run_setup(section_case()))
    assert np.max(np.abs(F0)) < 1e-10


def test_start_advance_checkpoint_restore(short_solver):
    s = short_solver
    case = section_case()
    s.start(run_setup(case, dt=0.1, qdot0=(0.0, 0.01)))
    q = lambda n: np.array([0.001 * n, 0.002 * math.sin(0.3 * n)])  # noqa: E731
    qd = lambda n: np.array([0.01, 0.006 * math.cos(0.3 * n)])  # noqa: E731
    c0 = s.counters.fluid_solves
    s.advance(q(1), qd(1))
    s.advance(q(2), qd(2))
    tok = s.checkpoint()
    F3 = s.advance(q(3), qd(3))
    s.advance(q(4), qd(4))
    s.restore(tok)
    F3b = s.advance(q(3), qd(3))
    np.testing.assert_array_equal(F3, F3b)
    assert s.counters.fluid_solves - c0 == 5
    assert s.counters.pseudo_iterations > 0 and s.counters.wall_time_s > 0
    # pitching up raises the lift: F_h = -V^2/pi c_l < 0
    assert F3[0] < 0.0


def test_negative_density_is_flow_diverged(short_solver):
    s = short_solver
    s.start(run_setup(section_case(), dt=0.1))
    k = s.kernels
    U = k.U.to_numpy()
    U[5, 3, 0] = -1.0
    k.U.from_numpy(U)
    with pytest.raises(FlowDivergedError):
        s.advance(np.zeros(2), np.zeros(2))


def test_stalled_multigrid_cycle_drops_its_coarsest_level(short_solver, monkeypatch):
    """A cycle whose residual grows is given up: the step restarts from its initial guess with one
    level fewer, which the rest of the run keeps; with the fine grid alone a blow-up is an error."""
    s = short_solver
    s.start(run_setup(section_case(), dt=0.1))
    full = s.mg.active
    assert full > 1
    real = s.mg.cycle
    calls = {"n": 0}

    def growing_on_all_levels(*args, **kw):
        r = real(*args, **kw)
        level = args[3] if len(args) > 3 else kw.get("level", 0)  # the cycle recurses through itself
        if s.mg.active == full and level == 0:
            calls["n"] += 1
            return 1.2 ** calls["n"]  # a growing mode while every level is used (the real cycle still runs)
        return r

    monkeypatch.setattr(s.mg, "cycle", growing_on_all_levels)
    monkeypatch.setitem(s.settings, "pseudo_max_iter", 40)
    s.advance(np.zeros(2), np.zeros(2))
    assert s.level_drops == [(1, full - 1, "stalled")]
    assert s.mg.active == full - 1
    n_stalled = calls["n"]
    assert n_stalled == 15  # STALL_CYCLES
    s.advance(np.zeros(2), np.zeros(2))  # the next step keeps the reduced cycle
    assert s.mg.active == full - 1 and calls["n"] == n_stalled
    s.start(run_setup(section_case(), dt=0.1))  # a new run starts with every level again
    assert s.mg.active == full and s.level_drops == []


@pytest.mark.slow
def test_subsonic_steady_flow_has_no_lift_and_no_drag():
    """NACA 0012 at M 0.5, alpha 0: a subsonic inviscid flow has zero lift by symmetry and zero drag
    (d'Alembert: no shocks, no viscosity, no trailing vortex in 2-D), so cd measures the scheme's
    spurious entropy.

    The default smoother (five stages at CFL 6 with residual smoothing) grows a trailing-edge mode
    here after a residual drop of about 1e-2 (pressure negative at iteration 1314; likewise M 0.3-0.7;
    the plain five-stage scheme at CFL 2.5 converges, as does k4 = 1/8, so the steady discrete
    solution exists and the smoothed pseudo-time scheme is what fails); the steady start-up then
    falls back to the plain scheme (``STEADY_FALLBACK_CFL``).  Measured: 7244 iterations, cd = -3.3e-5.
    """
    s = Euler2D(steady_cache=False)
    s.setup_section("naca0012", 0.5, a=-0.5)
    info = s.steady_info
    print(f"M 0.5: {info['smoother']}, {info['iterations']} iterations, cl {info['cl']:.2e}, cd {info['cd']:.2e}")
    assert "fallback" in info["smoother"]
    assert abs(info["cl"]) < 1e-8
    assert abs(info["cd"]) < 1e-3  # against 0.0223 for the transonic case above


@pytest.mark.slow
def test_subsonic_pitching_lift_against_theodorsen():
    """NACA 0012 pitching about the quarter chord at M 0.5, alpha = 1 deg sin(w t), k = 0.1, N = 40.

    Reference: Theodorsen's incompressible lift of a flat plate (Bisplinghoff, Ashley & Halfman,
    sec. 5-6), c_l / alpha = pi (i k + k^2 a) + 2 pi C(k) [1 + i k (1/2 - a)] with a = -1/2 and the
    exact C(k) = H1(k) / (H1(k) + i H0(k)) (Hankel functions of the second kind): 5.33 /rad at
    -2.6 deg, scaled by Prandtl-Glauert 1/sqrt(1 - M^2) to 6.15 /rad.  At k = 0.1 the compressible
    amplitude stays close to that scaling, while compressibility adds phase lag (the wave delay
    Theodorsen's theory lacks) and the 12 % thickness a few per cent of lift; so the bounds: the
    amplitude within 8 % of 6.15 /rad, the lift lagging the motion by more than the incompressible
    2.6 deg and less than 20 deg.  Measured: 6.24 /rad at -10.8 deg, 8.1 cycles per step.
    """
    from benchsuite_plugins.flow.euler2d.studies.pitching import ForcedPitching, forced_pitching, theodorsen_pitching

    motion = ForcedPitching(name="m05-pitch", airfoil="naca0012", mach=0.5, alpha0_deg=0.0, alpha1_deg=1.0, k=0.1)
    r = forced_pitching(motion, steps_per_cycle=40, cycles=2)
    CL = r.cl1
    theo, _ = theodorsen_pitching(motion.k, motion.a)
    ref = abs(theo) / math.sqrt(1.0 - motion.mach**2)
    print(f"M 0.5 pitching: |cl1|/alpha1 = {abs(CL):.3f} /rad at {math.degrees(np.angle(CL)):.1f} deg; "
          f"Theodorsen x Prandtl-Glauert {ref:.3f} /rad at {math.degrees(np.angle(theo)):.1f} deg; "
          f"{r.pseudo_per_step:.1f} cycles/step")
    assert abs(CL) == pytest.approx(ref, rel=0.08)
    assert -20.0 < math.degrees(np.angle(CL)) < math.degrees(np.angle(theo))


def test_steady_state_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path))
    a = Euler2D(steady_drop=1e-1, multigrid=1)  # the steady state runs on the fine grid alone
    a.prepare(section_case("naca0012", a=-0.5), 0.7)
    assert a.steady_info["cached"] is False
    files = list((tmp_path / "euler2d").glob("steady-*.npy"))
    assert len(files) == 1
    b = Euler2D(steady_drop=1e-1, multigrid=1)
    b.prepare(section_case("naca0012", a=-0.5), 0.7)
    assert b.steady_info["cached"] is True
    np.testing.assert_array_equal(a._steady_U, b._steady_U)
    c = Euler2D(steady_drop=1e-1, k4=1.0 / 64.0, multigrid=1)  # another setting -> another key
    assert c.settings["k4"] != a.settings["k4"]
    c.prepare(section_case("naca0012", a=-0.5), 0.7)
    assert c.steady_info["cached"] is False
    # the cache is keyed by the code that computes the state: other code never reads this one's
    from benchsuite_plugins.flow.euler2d import code_digest
    import benchsuite_plugins.flow.euler2d.solver as solver_module

    assert a.steady_info["code"] == code_digest() and a.steady_info["computed_at"]
    monkeypatch.setattr(solver_module, "code_digest", lambda: "0" * 20)
    d = Euler2D(steady_drop=1e-1, multigrid=1)
    d.prepare(section_case("naca0012", a=-0.5), 0.7)
    assert d.steady_info["cached"] is False and d.steady_info["code"] == "0" * 20


# --------------------------------------------------------------------------------------------
# validation (slow)


@pytest.mark.slow
@pytest.mark.parametrize("level, tol_cl, tol_cd", [("coarse", 0.04, 0.05), ("medium", 0.03, 0.04)])
def test_naca0012_transonic_steady(level, tol_cl, tol_cd):
    """AGARD-AR-211 case 1: NACA 0012, M 0.8, alpha 1.25 deg vs Vassberg & Jameson (2010)."""
    s = Euler2D(mesh=level, alpha0=1.25)
    s.setup_section("naca0012", 0.8, a=-0.5)
    c = s.steady_info
    assert c["cl"] == pytest.approx(0.3513, rel=tol_cl)
    assert c["cd"] == pytest.approx(0.02257, rel=tol_cd)


@pytest.mark.slow
def test_naca0012_mesh_convergence_trend():
    """cl and cd approach the grid-converged values monotonically from coarse to medium."""
    out = {}
    for level in ("coarse", "medium"):
        s = Euler2D(mesh=level, alpha0=1.25)
        s.setup_section("naca0012", 0.8, a=-0.5)
        out[level] = s.steady_info
    assert abs(out["medium"]["cl"] - 0.3513) < abs(out["coarse"]["cl"] - 0.3513)
    assert abs(out["medium"]["cd"] - 0.02257) < abs(out["coarse"]["cd"] - 0.02257)


@pytest.mark.slow
def test_naca0012_far_field_error_is_first_order_in_the_inverse_radius():
    """The lift and drag deficit at the default 100-chord far field is the boundary's truncation: the
    boundary imposes the free stream without the circulation's point-vortex correction, so the error
    falls as 1/R (Thomas & Salas, AIAA J. 24(7), 1986): on the coarse mesh with the boundary at 100, 200
    and 400 chords the changes halve, and the values extrapolated in 1/R agree with the grid-converged
    values of Vassberg & Jameson (2010) far closer than the coarse mesh at 100 chords does (-1.0 %, -1.1 %)."""
    from benchsuite_plugins.flow.euler2d.studies.steady import far_field_extrapolation, steady_solution

    pts = [steady_solution("coarse", R) for R in (100.0, 200.0, 400.0)]
    for name, ref in (("cl", 0.3513), ("cd", 0.02257)):
        f = [getattr(q, name) for q in pts]
        ratio = (f[1] - f[0]) / (f[2] - f[1])
        f_inf = far_field_extrapolation(200.0, f[1], 400.0, f[2])
        print(f"{name}: {f[0]:.6f} {f[1]:.6f} {f[2]:.6f}, change ratio {ratio:.3f}, extrapolated {f_inf:.6f} "
              f"({f_inf / ref - 1:+.2%} against {ref})")
        assert f[0] < f[1] < f[2] and 1.6 < ratio < 2.4
        assert f_inf == pytest.approx(ref, rel=0.006)


def test_theodorsen_pitching_and_first_harmonics():
    """The linear references of the pitching validations.  Theodorsen (Bisplinghoff, Ashley & Halfman
    sec. 5-6): the quasi-steady limit k -> 0 is the flat plate's 2 pi lift slope and, about the
    quarter chord, no moment; at k = 0.1 about the quarter chord the lift is 5.33 /rad at -2.6 deg
    (|C(0.1)| = 0.8319), and the moment is pi/2 (3/8 k^2 - i k), a pure pitch damping of 0.157 /rad
    lagging by 87.9 deg.  About the mid-chord (a = 0) the circulatory lift acts a quarter chord ahead
    of the pivot: at k -> 0, c_m = c_l / 4."""
    from benchsuite_plugins.flow.euler2d.studies.pitching import first_harmonic, theodorsen_pitching

    lift, moment = theodorsen_pitching(1e-6, -0.5)
    assert lift == pytest.approx(2.0 * math.pi, rel=1e-4) and abs(moment) < 1e-5
    lift, moment = theodorsen_pitching(0.1, -0.5)
    assert abs(lift) == pytest.approx(5.32, abs=0.01) and math.degrees(np.angle(lift)) == pytest.approx(-2.64, abs=0.05)
    assert moment == pytest.approx(0.5 * math.pi * (0.375 * 0.01 - 0.1j), rel=1e-12)
    lift, moment = theodorsen_pitching(1e-6, 0.0)
    assert moment.real == pytest.approx(lift.real / 4.0, rel=1e-4)
    t = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    assert first_harmonic(t, 0.3 + 2.0 * np.cos(t + 0.4), 1.0) == pytest.approx(2.0 * np.exp(0.4j), abs=1e-12)


def test_ct5_report_writes_loops_harmonics_and_provenance(tmp_path, monkeypatch):
    """The CT5 report's files and header, from a cheap run (a loose steady state, one cycle of 8 steps);
    each run is a stored unit, and a second run of the study rebuilds the report from them."""
    import dataclasses

    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler2d.studies import ct5

    real, asked = ct5.forced_pitching, []

    def pitching(motion, steps_per_cycle=48, cycles=3, settings=None, progress=None):
        """The sensitivity runs (twice the steps, the medium mesh) stand in as the base run scaled by 1 %
        and 2 %: their cost is the slow validation's, the table is what this test checks."""
        asked.append((steps_per_cycle, (settings or {}).get("mesh", "coarse")))
        if len(asked) == 1:
            pitching.base = real(motion, steps_per_cycle, cycles, settings, progress)
            return pitching.base
        f = 1.01 if len(asked) == 2 else 1.02
        return dataclasses.replace(pitching.base, cl1=f * pitching.base.cl1, cm1=pitching.base.cm1)

    monkeypatch.setattr(ct5, "forced_pitching", pitching)
    monkeypatch.setattr(ct5, "CT5_SETTINGS", dict(ct5.CT5_SETTINGS, steady_drop=1e-2, steady_cache=False))
    options = {"steps_per_cycle": "8", "cycles": "1", "sensitivity": "true"}
    summary, ctx = run_study(ct5.STUDY, tmp_path, options, command="test ct5", quiet=True)
    assert asked == [(8, "coarse"), (16, "coarse"), (8, "medium")] and ctx.computed == 3
    out = tmp_path / "agard-ct5" / "euler2d"
    assert {p.name for p in out.iterdir()} == {"report.md", "loops.png", "history.csv", "units"}
    md = (out / "report.md").read_text()
    assert "- Produced by: `test ct5`" in md and "- Git commit:" in md and "- Machine:" in md
    assert "Not compared with published CT5 data" in md
    assert "| 16 steps a cycle |" in md and "(+1.00%)" in md and "| medium mesh |" in md and "(+2.00%)" in md
    hist = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)
    assert hist.shape == (8, 4) and np.isfinite(hist).all()
    assert np.isfinite(summary["cl1_per_rad"]) and summary["cl1_per_rad"] > 1.0  # the lift follows the pitch
    assert hist[:, 2] == pytest.approx(pitching.base.cl, rel=1e-7)  # written to 8 digits

    asked.clear()
    again, ctx = run_study(ct5.STUDY, tmp_path, options, command="test ct5", quiet=True)
    assert asked == [] and (ctx.reused, ctx.computed) == (3, 0) and again == summary
    assert (out / "report.md").read_text().split("- Machine:")[1] == md.split("- Machine:")[1]


@pytest.mark.slow
def test_agard_ct5_pitching_first_harmonics():
    """AGARD CT5: NACA 0012 pitching about the quarter chord, M 0.755, alpha = 0.016 + 2.51 sin(wt) deg,
    k = w c / 2U = 0.0814 (Landon, AGARD-R-702, 1982, data set 3).

    The first harmonics of cl and cm (about the quarter chord) are computed over the third cycle.
    The bounds are those of the physics, each from a theory this code does not use (Theodorsen's
    incompressible flat plate at this k and pivot, ``theodorsen_pitching``: lift 5.47/rad lagging
    3.3 deg, moment 0.128/rad at -88 deg; the Prandtl-Glauert quasi-steady slope 2 pi / beta = 9.58/rad),
    not a digitised data set: compressibility raises the lift above the incompressible amplitude and
    below the quasi-steady one and lags it more than incompressible flow does (by less than 45 deg);
    the moment is larger than the incompressible one, a small part of the lift, and lags the motion in
    the quadrant of pitch damping (its out-of-phase part opposes the pitch rate).  Measured at e9d76d9:
    8.23/rad at -21.5 deg, 0.277/rad at -110.7 deg; the report's sensitivity study bounds the numerical
    error far inside these bands (twice the steps: +0.15 %, -0.11 %; the medium mesh: +0.32 % and
    -0.14 deg, -0.68 % and -1.8 deg).  No published first-harmonic values could be pinned: a
    search of the stored public pages, documentation and code (for Landon's AGARD-R-702 data set 3,
    Davis 1982, Venkatakrishnan & Jameson, AIAA J. 26(8) 1988, Batina 1989/1990, Kim & Lee) found
    none of their tables, and numbers quoted from memory are not a source.  Pin them here once
    they are transcribed from AGARD-R-702 (experiment) or one of those Euler computations.
    """
    from benchsuite_plugins.flow.euler2d.studies.ct5 import CT5_SETTINGS
    from benchsuite_plugins.flow.euler2d.studies.pitching import CT5, forced_pitching

    mach = CT5.mach
    r = forced_pitching(CT5, steps_per_cycle=48, cycles=3, settings=CT5_SETTINGS)
    amp_cl, ph_cl = abs(r.cl1), math.degrees(np.angle(r.cl1))
    amp_cm, ph_cm = abs(r.cm1), math.degrees(np.angle(r.cm1))
    print(f"CT5: |cl1|/alpha1 = {amp_cl:.3f} /rad, phase {ph_cl:.1f} deg; |cm1|/alpha1 = {amp_cm:.4f} /rad, "
          f"phase {ph_cm:.1f} deg; pseudo-iterations/step {r.pseudo_per_step:.1f}")
    from benchsuite_plugins.flow.euler2d.studies.pitching import theodorsen_pitching

    lift_inc, moment_inc = theodorsen_pitching(CT5.k, -0.5)
    assert abs(lift_inc) < amp_cl < 2.0 * math.pi / math.sqrt(1 - mach**2)
    assert -45.0 < ph_cl < math.degrees(np.angle(lift_inc))          # lags, and more than incompressible flow
    assert abs(moment_inc) < amp_cm < 0.05 * amp_cl
    assert -160.0 < ph_cm < -60.0                                     # pitch damping's quadrant


def _pitching_step_errors(airfoil, mach, time_order, pseudo_tol=1e-4):
    """Errors of c_l and c_m at N = 16, 32, 64 steps a period against N = 128: the airfoil pitching
    about the quarter chord, alpha = 0.5 deg sin(w t), k = 0.1, from rest, over the second half of
    the first period (t-aligned samples at t = T/2, 5T/8, ..., T)."""
    from benchsuite_plugins.flow.euler2d.studies.pitching import ForcedPitching, forced_pitching

    motion = ForcedPitching(name="step-order", airfoil=airfoil, mach=mach, alpha0_deg=0.0, alpha1_deg=0.5, k=0.1)
    settings = dict(pseudo_tol=pseudo_tol, pseudo_max_iter=300, time_order=time_order)
    out = {}
    for N in (16, 32, 64, 128):
        r = forced_pitching(motion, steps_per_cycle=N, cycles=1, settings=settings)
        out[N] = np.column_stack([r.cl, r.cm])[N // 2 - 1::N // 8]
    err = {N: np.max(np.abs(out[N] - out[128]), axis=0) for N in (16, 32, 64)}
    print(f"BDF{time_order}, {airfoil} M {mach}: cl errors {err[16][0]:.2e} {err[32][0]:.2e} {err[64][0]:.2e} "
          f"(ratios {err[16][0] / err[32][0]:.2f}, {err[32][0] / err[64][0]:.2f}); cm errors {err[16][1]:.2e} "
          f"{err[32][1]:.2e} {err[64][1]:.2e} (ratios {err[16][1] / err[32][1]:.2f}, {err[32][1] / err[64][1]:.2f})")
    return err


@pytest.mark.slow
def test_dual_time_steps_converge_at_second_order():
    """Time accuracy: BDF2 dual time converges at second order in the physical step.

    NACA 64A010 at M 0.8 (the Isogai section's flow, shocks on both surfaces) pitching about the
    quarter chord, alpha = 0.5 deg sin(w t), k = 0.1, from rest (coarse mesh, pseudo-iterations
    converged to a 1e-4 drop so that they do not pollute the step error).  c_l and c_m over the
    second half of the first period at N = 16, 32 and 64 steps per period are compared with N = 128
    (t-aligned samples).  For a second-order method the differences d_N = C (1/N^2 - 1/128^2) give
    d_16/d_32 = 63/15 = 4.2 and d_32/d_64 = 15/3 = 5.0 (first order: 2.1 and 2.3).  Measured: c_l
    4.12 and 4.90, c_m 3.25 and 4.47 (c_l errors 1.5e-3, 3.7e-4, 7.5e-5).
    """
    err = _pitching_step_errors("naca64a010", 0.8, time_order=2)
    r1 = err[16] / err[32]
    r2 = err[32] / err[64]
    assert np.all(r1 > 3.0) and np.all(r1 < 5.5)
    assert np.all(r2 > 3.5) and np.all(r2 < 7.0)


@pytest.mark.slow
def test_bdf3_steps_converge_at_third_order():
    """``time_order=3``: BDF3, started by a trapezoidal and a BDF2 step, converges at third order.

    NACA 0012 at M 0.5 (no shock: at M 0.8 the shocks crossing cells make the step error erratic
    below 1e-4, measured ratios 8.7 and 5.5 for c_l), otherwise as the second-order test.  For a
    third-order method d_N = C (1/N^3 - 1/128^3) gives d_16/d_32 = 8.11 and d_32/d_64 = 9.0 (second
    order: 4.2 and 5.0).  Measured (c_l): errors 2.0e-4, 2.8e-5, 3.3e-6, ratios 7.30 and 8.55; c_m's
    error at N = 64 (2.5e-7) is at the pseudo-time tolerance's level, so only c_l is checked.
    """
    err = _pitching_step_errors("naca0012", 0.5, time_order=3)
    r1 = err[16][0] / err[32][0]
    r2 = err[32][0] / err[64][0]
    assert 6.5 < r1 < 10.0
    assert 7.0 < r2 < 11.0


@pytest.mark.slow
def test_pseudo_tolerance_keeps_time_accuracy():
    """Halving the default pseudo-time tolerance (0.01) changes c_l and c_m over a pitching-plunging
    cycle of the Isogai section (M 0.8, the case's dt at N = 40, 1 deg pitch, 0.02 b plunge leading
    by 90 deg) by less than 0.1 % of their ranges: the default tolerance keeps the time accuracy.

    Measured here (coarse mesh, at 05e15db): 0.01 -> 21.6 cycles/step, 0.005 -> 24.7 (these 50 steps
    start from rest, so they cost more than a flutter run's).  Measured when 0.1 was the default (an
    earlier solver): against a reference converged to a 1e-5 drop 0.1 was within 0.04 %, a fixed 20
    cycles within 0.02 %, and 20 cycles of the single grid 1 % off (the unconverged steps lag the
    motion).  0.1 is not fine enough for the flutter speed's convergence with N (see the solver's
    notes), hence 0.01.
    """
    from benchsuite.simulate import resolve_case, time_step

    case = resolve_case(os.path.join(os.path.dirname(__file__), "..", "..", "cases", "isogai-a.toml"))
    st = typical_section(-2.0, 1.8, 3.48, 1.0, 60.0)
    N, steps = 40, 50
    out = {}
    default = Euler2D.settings_spec["pseudo_tol"].default
    for tol in (default, 0.5 * default):
        s = Euler2D(pseudo_tol=tol)
        s.prepare(case, 0.8)
        dt = time_step(case, s, N)
        omega = 2.0 * math.pi / (N * dt)
        ah, aa = 0.02, math.radians(1.0)

        def q(tau):
            return (np.array([ah * math.cos(omega * tau), aa * math.sin(omega * tau)]),
                    np.array([-ah * omega * math.sin(omega * tau), aa * omega * math.cos(omega * tau)]))

        s.start(RunSetup(case=case, structure=st, vstar=0.81, dt=dt, q0=q(0.0)[0], qdot0=q(0.0)[1]))
        c = [(s.advance(*q(n * dt)), s.coefficients())[1] for n in range(1, steps + 1)]
        out[tol] = (np.array([x["cl"] for x in c])[-N:], np.array([x["cm"] for x in c])[-N:])
        print(f"pseudo_tol {tol:g}: {s.counters.pseudo_iterations / s.counters.fluid_solves:.1f} cycles/step")
    (cl1, cm1), (cl2, cm2) = out[default], out[0.5 * default]
    assert np.max(np.abs(cl1 - cl2)) < 1e-3 * np.ptp(cl2)
    assert np.max(np.abs(cm1 - cm2)) < 1e-3 * np.ptp(cm2)


@pytest.mark.slow
def test_isogai_case_a_flutter_speed():
    """Isogai Case A at M 0.8: flutter speed index within 3 % of 0.810 (Zhang, Jiang & Ye 2007, sec. 5).

    dt = T_f / N with the case file's euler2d reference frequency (0.979) and N = 40, the paper's
    smallest (HLM4's stability limit on this structure is about omega_max dt = 0.9, and its second
    mode, 5.34 omega_alpha, gets 0.86 here); 10 periods, the growth rate identified over the last 5.
    Measured with the one flutter search (at e9a31ea, 3 runs): V_f* = 0.830857 (+2.6 %), omega_f =
    0.97952 omega_alpha; the sweep's unit at N = 40 gives 0.830858.  Mesh convergence (not run here:
    20 min): the medium mesh gave V_f* = 0.8270 (+2.1 %), omega_f = 0.9777 (at bd50829).

    The frequency has no published value for this case (the paper gives none): it is checked against
    a bound that does not come from this code, the band between the in-vacuo coupled frequencies of
    the structure (flutter of a coalescence type turns between its two modes), and pinned, as a
    regression of this code, to its own measured 0.9795 within 0.5 %.  A tighter V* test than 3 %
    would need a mesh closer to convergence: the coarse-to-medium change is -0.4 %, so a 1 % band
    around 0.81 needs at least the fine mesh (16x the cells, some 4 h a search here, by estimate).
    """
    from benchsuite.flutter import find_flutter
    from benchsuite.simulate import resolve_case
    from benchsuite.structure import structure_from_case

    res = find_flutter("isogai-a", "euler2d", scheme="hlm4", n_per_period=40, periods=10, vstar_guess=0.81,
                       step=0.03, xtol=1e-3)
    print(f"isogai-a euler2d hlm4 N=40: V_f* = {res.flutter_speed_index}, omega_f = {res.flutter_frequency}, "
          f"{len(res.runs)} runs, {res.wall_time_s:.0f} s")
    assert res.status == "ok"
    assert res.flutter_speed_index == pytest.approx(0.810, rel=0.03)
    st = structure_from_case(resolve_case("isogai-a"))
    w_vacuo = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(st.M, st.K)).real))
    assert w_vacuo[0] < res.flutter_frequency < w_vacuo[1]
    assert res.flutter_frequency == pytest.approx(0.9795, rel=0.005)   # regression pin: euler2d's own value


@pytest.mark.slow
def test_isogai_explicit_adams_needs_more_steps_than_hlm4():
    """The paper's stability ordering on real CFD (Zhang, Jiang & Ye 2007, sec. 5: "Stable responses can
    only be achieved when ... N > 90 for the fourth-order EALM scheme", while about 50 steps suffice
    for the fourth-order HLM).  Isogai Case A on euler2d at V* = 0.729 (0.9 x 0.81), 6 periods:

    - N = 48: HLM4 decays as the converged response does (sigma = -0.0082 over 8 periods at N = 128,
      the median of eight schemes in ``reports/stability-scan``), EALM4 blows up (sigma = +2.9 at
      omega = 13.7, a parasitic root of Adams-Bashforth 4 driven by the flow's own response);
    - N = 108: EALM4 decays as the converged response does (the sweep's limit for it: N = 82).

    Measured at 3933b81 (2 min): HLM4 N = 48 sigma = -0.00812; EALM4 N = 48 diverged; EALM4 N = 108
    sigma = -0.00816.
    """
    from benchsuite.simulate import simulate

    sigma_c = -0.0082
    hlm = simulate("isogai-a", "euler2d", "hlm4", vstar=0.729, n_per_period=48, periods=6)
    ealm = simulate("isogai-a", "euler2d", "ealm4", vstar=0.729, n_per_period=48, periods=6)
    fine = simulate("isogai-a", "euler2d", "ealm4", vstar=0.729, n_per_period=108, periods=6)
    got = {name: (r.status, r.identify().growth_rate if r.status == "ok" else math.nan)
           for name, r in [("hlm4 N=48", hlm), ("ealm4 N=48", ealm), ("ealm4 N=108", fine)]}
    print(got)
    assert hlm.status == "ok" and got["hlm4 N=48"][1] == pytest.approx(sigma_c, abs=0.002)
    assert ealm.status == "diverged" or got["ealm4 N=48"][1] > 0.05
    assert fine.status == "ok" and got["ealm4 N=108"][1] == pytest.approx(sigma_c, abs=0.002)


def test_transonic_dip_stores_reuses_and_continues_its_flutter_points(tmp_path, monkeypatch):
    """The Mach sweep's bookkeeping, with the flutter search replaced by a known boundary: each search
    starts from the previous root, every point is a unit stored with its configuration and reused by a
    later run with the same one (recomputed for another N, or with ``force``), and the table and CSV
    carry the points."""
    import types

    import benchsuite.flutter
    import benchsuite.simulate
    from benchsuite.flutter import FlutterResult
    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler2d.studies import transonic_dip

    def boundary(M):
        return 0.83 - 4.0 * (M - 0.8) ** 2 - 0.5 * (M - 0.8)

    calls = []

    def fake_find(case, flow, scheme, n, *, periods, vstar_guess, step, xtol, on_run=None, run_cache=None):
        calls.append((case.mach, vstar_guess, n))
        v = boundary(case.mach)
        run = dict(vstar=v, growth_rate=0.0, frequency=0.95, status="ok", search_growth_rate=0.0, fluid_solves=430,
                   wall_time_s=1.0)
        return FlutterResult(search_status="ok", root=v, frequency=0.95 + case.mach / 100, growing_frequency=0.95,
                             vstar_guess=vstar_guess, runs=[run], omega_ref=0.979, case=case.name, solver="euler2d",
                             scheme=scheme, n_per_period=n)

    monkeypatch.setattr(benchsuite.flutter, "find_flutter", fake_find)
    monkeypatch.setattr(benchsuite.simulate, "make_solver", lambda c, *a, **k: types.SimpleNamespace(
        name="euler2d", steady_info=dict(iterations=2752, smoother="five-stage")))

    def dip(**options):
        return run_study(transonic_dip.STUDY, tmp_path, {"machs": "0.8,0.85,0.9", **options}, command="test dip",
                         quiet=True)

    summary, ctx = dip()
    out = tmp_path / "isogai-a" / "euler2d" / "transonic-dip"
    assert [c[0] for c in calls] == [0.8, 0.85, 0.9]
    assert calls[0][1] == 0.81  # the case's reference V_f* starts the first search
    assert calls[1][1] == pytest.approx(boundary(0.8)) and calls[2][1] == pytest.approx(boundary(0.85))
    pts = summary["points"]
    assert [p["flutter_speed_index"] for p in pts] == pytest.approx([boundary(M) for M in (0.8, 0.85, 0.9)])
    assert len(list((out / "units" / "flutter").glob("*.json"))) == 3 and ctx.computed == 3
    md = (out / "report.md").read_text()
    assert "- Produced by: `test dip`" in md and f"| 0.85 | {boundary(0.85):.4f} | 0.9585 | ok | 1 |" in md
    assert f"lowest flutter speed index of these Mach numbers is {boundary(0.9):.4f} at M 0.9" in md
    assert f"- M 0.85 (from {boundary(0.8):.4g}): {boundary(0.85):.4f} +0.0000 0.950" in md  # its runs
    assert f"- Found by {transonic_dip.SEARCH}: M 0.8, 0.85, 0.9" in md and "migrated" not in md
    csv = np.genfromtxt(out / "dip.csv", delimiter=",", names=True, dtype=None, encoding=None)
    assert list(csv["mach"]) == [0.8, 0.85, 0.9]

    calls.clear()
    _, ctx = dip()
    assert calls == [] and (ctx.reused, ctx.computed) == (3, 0)
    assert "ok (reused)" in (out / "report.md").read_text()
    dip(machs="0.85", n_per_period="80")  # another configuration
    assert calls == [(0.85, 0.81, 80)]
    calls.clear()
    run_study(transonic_dip.STUDY, tmp_path, {"machs": "0.8"}, force=True, quiet=True)
    assert calls == [(0.8, 0.81, 40)]


def test_transonic_dip_report_names_the_search_of_migrated_points(tmp_path):
    """The committed Isogai points came from the former search: the report built from their units says
    so, and that ``--force`` recomputes them with the one search; no search runs."""
    import shutil

    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler2d.studies import transonic_dip

    committed = Path(__file__).resolve().parents[2] / "reports" / transonic_dip.STUDY.out
    out = tmp_path / transonic_dip.STUDY.out
    shutil.copytree(committed / "units", out / "units")
    summary, ctx = run_study(transonic_dip.STUDY, tmp_path, command="test dip", quiet=True)
    assert (ctx.reused, ctx.computed) == (7, 0)
    md = (out / "report.md").read_text()
    assert "Brent's method" in md and "xtol 1e-3" in md and "--force` recomputes them with the one search" in md
    assert (out / "dip.csv").read_text() == (committed / "dip.csv").read_text()


def test_steady_report_extrapolates_a_one_over_r_error_and_writes_its_files(tmp_path, monkeypatch):
    """The grid and far-field report on made-up steady points: a far-field error exactly c / R must be
    extrapolated to the value at R = infinity, and the grid levels' observed order recovered."""
    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler2d.studies import steady as val

    cl_inf, cd_inf = 0.36, 0.0230

    def fake(level, far_field=None, case=None):
        R = 100.0 if far_field is None else far_field
        h = val.LEVEL_SPACING[level]
        return val.SteadyPoint(level=level, far_field=R, cells=12800, cl=cl_inf - 0.9 / R - 0.004 * h**2,
                               cd=cd_inf - 0.02 / R - 0.0003 * h**2, cm=-0.037, iterations=100, cached=False,
                               wall_time_s=1.0)

    monkeypatch.setattr(val, "steady_solution", fake)
    s, ctx = run_study(val.STUDY, tmp_path, command="test steady", quiet=True)
    out = tmp_path / "naca0012-steady" / "euler2d"
    assert {p.name for p in out.iterdir()} == {"report.md", "points.csv", "convergence.png", "summary.json", "units"}
    # the coarse level at 100 chords is one unit for both studies: 3 levels + 4 other radii
    assert (ctx.computed, ctx.reused) == (7, 1)
    # the far-field study runs on the coarse level (h = 1), the grid study at 100 chords
    assert s["far_cl_inf"] == pytest.approx(cl_inf - 0.004, rel=1e-12)
    assert s["far_cd_inf"] == pytest.approx(cd_inf - 0.0003, rel=1e-12)
    assert s["far_ratio_cl"] == pytest.approx(2.0) and s["grid_order_cl"] == pytest.approx(2.0)
    assert s["grid_extrapolated_cl"] == pytest.approx(cl_inf - 0.009, rel=1e-9)
    assert s["estimate_cl"] == pytest.approx(cl_inf, rel=1e-9)  # both limits together
    md = (out / "report.md").read_text()
    assert "- Produced by: `test steady`" in md and "| fine | 12800 |" in md


def test_responses_vs_vstar_plots_each_run_and_summarises_it(tmp_path, monkeypatch):
    """The responses figure's writer on made-up runs: one curve pair, one summary row and one stored
    unit per V*; the solver is made only for runs that are not stored."""
    import types

    import benchsuite.simulate
    from benchsuite.validate import run_study
    from benchsuite_plugins.flow.euler2d.studies import responses

    def fake_sim(case, flow, scheme, vstar, n_per_period, periods):
        t = np.linspace(0.0, 10.0, 41)
        g = vstar - 0.81
        q = np.column_stack([0.01 * np.exp(g * t) * np.sin(t), 0.02 * np.exp(g * t) * np.cos(t)])
        return types.SimpleNamespace(t=t, q=q, status="ok", fluid_solves=41, pseudo_iterations=400,
                                     identify=lambda: types.SimpleNamespace(growth_rate=g, frequency=1.0))

    made = []
    monkeypatch.setattr(benchsuite.simulate, "simulate", fake_sim)
    monkeypatch.setattr(benchsuite.simulate, "make_solver", lambda c, *a, **k: made.append(c.name) or
                        types.SimpleNamespace(name="euler2d", settings=dict(mesh="coarse")))
    s, ctx = run_study(responses.STUDY, tmp_path, {"vstars": "0.75,0.87"}, command="test responses", quiet=True)
    out = tmp_path / "isogai-a" / "euler2d"
    assert (out / "responses_vs_vstar.png").exists() and (out / "responses_vs_vstar.json").exists()
    assert [r["vstar"] for r in s["runs"]] == [0.75, 0.87] and made == ["isogai-a"] and ctx.computed == 2
    assert s["runs"][0]["growth_rate"] == pytest.approx(-0.06) and s["runs"][1]["steps"] == 40
    again, ctx = run_study(responses.STUDY, tmp_path, {"vstars": "0.75,0.87"}, command="test responses", quiet=True)
    assert made == ["isogai-a"] and ctx.reused == 2
    assert [{k: v for k, v in r.items() if k != "wall_time_s"} for r in again["runs"]] == \
        [{k: v for k, v in r.items() if k != "wall_time_s"} for r in s["runs"]]
