"""The euler3d flow solver: registered, coupled to the modal structure, symmetric, replayable, time-accurate.

The fast tests run on a small O-H grid (32 x 8 x 12 cells) of the same generator; the slow ones on
the coarse level, against references computed independently of this code."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchsuite.api import BenchsuiteError, RunSetup
from benchsuite.structure import structure_from_case

SMALL = dict(ni=32, nj=8, n_wing=6, n_cap=2, n_out=4)
N_PER_PERIOD = 50


@pytest.fixture(scope="module")
def case(registry):
    return registry.case("agard445.6")


def _solver(registry, case, mach=0.901, **settings):
    sol = registry.solver("euler3d")(**settings)
    sol.prepare_grid(case, mach, **SMALL)
    return sol


@pytest.fixture(scope="module")
def small(registry, case):
    return _solver(registry, case)


def _setup(case, vstar=0.37, n=N_PER_PERIOD, q0=None):
    st = structure_from_case(case)
    dt = 2.0 * math.pi / case.flutter_frequency / n
    return RunSetup(case=case, structure=st, vstar=vstar, dt=dt, q0=np.zeros(4) if q0 is None else q0,
                    qdot0=np.zeros(4))


def test_registered_as_the_case_s_default_solver(registry, case):
    from benchsuite_plugins.flow.euler3d.solver import Euler3D

    assert registry.solver("euler3d") is Euler3D and case.default_solver == "euler3d"
    assert {"mesh", "density_basis", "time_order", "pseudo_tol"} <= set(Euler3D.settings_spec)


def test_zero_incidence_gives_zero_lift_and_incidence_reverses_it(registry, case, small):
    """The grid and the section are symmetric about z = 0: at zero incidence no lift, and at -1 deg
    the lift of +1 deg with its sign reversed (to round-off), positive for positive incidence."""
    assert abs(small.steady_info["cl"]) < 1e-12
    up = _solver(registry, case, alpha0=1.0, steady_cache=False).steady_info["cl"]
    down = _solver(registry, case, alpha0=-1.0, steady_cache=False).steady_info["cl"]
    assert up > 0.01
    assert abs(up + down) < 1e-9 * abs(up)


def test_forces_are_the_scaled_modal_projection_of_the_wall_pressure(case, small):
    """F_i = s C_i, with s = rho_f mu V*^2 b_s^2 L^3 / (2 m_1) (scaling.force_scale) evaluated here
    from the case's numbers by hand, and C_i the projection of (p - p_inf) / q_inf on mode i."""
    F0 = small.start(_setup(case, vstar=0.37))
    p = 1.867 / (143.92 * 0.13044) * 1.716 / 1.867            # the equivalent density, kg/m^3
    s = 0.5 * p * 143.92 * 0.37**2 * 0.2794**2 * 0.5587**3 / 2.9107e-4
    np.testing.assert_allclose(F0, s * small.modal_coefficients(), rtol=1e-12)
    assert abs(s - small._run["force_scale"]) < 1e-12 * s


def test_bending_upward_unloads_the_wing_and_the_flow_resists_the_motion(case, small):
    """Mode 1 (first bending, tip up for q > 0) moved up from rest: the moving wall compresses the
    air above it, so the first generalised force opposes the motion (aerodynamic damping, negative
    work), and it grows with the speed of the motion."""
    small.start(_setup(case))
    forces = []
    for n in range(1, 4):
        forces.append(small.advance(np.array([0.002 * n, 0.0, 0.0, 0.0]), np.zeros(4))[0])
    assert forces[-1] < 0.0
    small.start(_setup(case))
    faster = [small.advance(np.array([0.004 * n, 0.0, 0.0, 0.0]), np.zeros(4))[0] for n in range(1, 4)]
    assert faster[-1] < 1.5 * forces[-1]


def test_checkpoint_and_restore_replay_a_step_bit_for_bit(case, small):
    small.start(_setup(case))
    qs = [np.array([0.001, -0.0005, 0.0002, 0.0001]) * n for n in range(1, 6)]
    for q in qs[:2]:
        small.advance(q, np.zeros(4))
    token = small.checkpoint()
    counters = small.counters.pseudo_iterations
    first = [small.advance(q, np.zeros(4)) for q in qs[2:]]
    small.restore(token)
    again = [small.advance(q, np.zeros(4)) for q in qs[2:]]
    for a, b in zip(first, again):
        assert np.array_equal(a, b)
    assert small.counters.pseudo_iterations > counters


def test_steady_state_is_cached_and_reloaded(registry, case, tmp_path, monkeypatch):
    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path))
    a = _solver(registry, case)
    assert a.steady_info["cached"] is False and list((tmp_path / "euler3d").glob("steady-*.npy"))
    b = _solver(registry, case)
    assert b.steady_info["cached"] is True
    assert np.array_equal(a._steady_U, b._steady_U)
    assert b.steady_info["key"] == a.steady_key()


def test_bad_input_is_one_clear_error(registry, case, small):
    sol = registry.solver("euler3d")()
    with pytest.raises(BenchsuiteError, match="start\\(\\) before prepare"):
        sol.start(_setup(case))
    with pytest.raises(BenchsuiteError, match="outside the supported range"):
        sol.prepare_grid(case, 2.0, **SMALL)
    with pytest.raises(BenchsuiteError, match="is not a modal wing"):
        sol.prepare_grid(registry.case("isogai-a"), 0.8, **SMALL)
    small.start(_setup(case))
    with pytest.raises(BenchsuiteError, match="expects 4 modal amplitudes"):
        small.advance(np.zeros(2), np.zeros(2))
    with pytest.raises(BenchsuiteError, match=r"folds at modal amplitudes q = \[.*\] at physical step 1"):
        small.advance(np.array([0.0, 0.0, 60.0, 0.0]), np.zeros(4))
    with pytest.raises(BenchsuiteError, match="pseudo_tol"):
        registry.solver("euler3d")(pseudo_tol=2.0)


def _harmonic_forces(sol, case, n, time_order, periods=0.5):
    """F(t) under a prescribed harmonic motion of mode 2 (first torsion) at the flutter frequency,
    ``n`` steps a period, started from rest with zero velocity (``q = a (1 - cos w t)``: a start
    with a velocity would be an impulse that no time step resolves); the forces at the end of
    ``periods``."""
    run = _setup(case, n=n)
    sol.start(run)
    w = case.flutter_frequency
    F = None
    for m in range(1, int(round(periods * n)) + 1):
        t = m * run.dt
        F = sol.advance(np.array([0.0, 0.02 * (1.0 - math.cos(w * t)), 0.0, 0.0]), np.zeros(4))
    return F


@pytest.mark.slow
def test_harmonic_motion_converges_in_time_at_the_order_of_the_bdf_formula(registry, case):
    """The forces after half a period of prescribed torsion at N = 20, 40, 80 and 160 steps a
    period: the differences of successive solutions fall by 4 a halving with BDF2 and by 2 with
    BDF1, the observed order log2 |F_N - F_2N| / |F_2N - F_4N| (pseudo-time converged to 1e-7 so
    that only the physical-time error is left)."""
    orders = {}
    for time_order in (1, 2):
        sol = _solver(registry, case, time_order=time_order, pseudo_tol=1e-7, pseudo_max_iter=2000)
        F = [_harmonic_forces(sol, case, n, time_order) for n in (20, 40, 80, 160)]
        d = [np.abs(F[i] - F[i + 1]).max() for i in range(3)]
        orders[time_order] = [math.log2(d[i] / d[i + 1]) for i in range(2)]
    print("observed orders (BDF1, BDF2):", orders)
    assert 0.8 < orders[1][-1] < 1.3, orders
    assert 1.7 < orders[2][-1] < 2.4, orders


def test_reference_area_is_the_planform_s():
    """cl's reference area, from the grid's wall nodes, is the trapezoid's b (c_r + c_t) / 2 in root chords."""
    from benchsuite_plugins.flow.euler3d.mesh import make_mesh
    from benchsuite_plugins.flow.euler3d.solver import _planform_area

    assert _planform_area(make_mesh("coarse")) == pytest.approx(0.762 * (0.5587 + 0.3686) / 2 / 0.5587**2, rel=1e-12)


def _torsion_history(sol, case, n=N_PER_PERIOD, periods=0.5):
    """Each step's forces under the prescribed torsion of :func:`_harmonic_forces`."""
    run = _setup(case, n=n)
    sol.start(run)
    w = case.flutter_frequency
    return np.array([sol.advance(np.array([0.0, 0.02 * (1.0 - math.cos(w * m * run.dt)), 0.0, 0.0]), np.zeros(4))
                     for m in range(1, int(round(periods * n)) + 1)])


@pytest.mark.slow
def test_default_pseudo_tolerance_keeps_the_forces_time_accurate(registry, case):
    """An unconverged dual-time step lags the motion, so ``pseudo_tol`` is a time-accuracy setting
    (euler2d's notes): over half a period of prescribed torsion at the main job's N = 50 on the
    small grid, the default 1e-2 against a converged 1e-5 moves each generalised force by less
    than 0.5 % of its range, and ten times tighter (1e-3) by less than 0.1 % (measured at
    cfb654f+: 0.19 % and 0.042 %)."""
    ref = _torsion_history(_solver(registry, case, pseudo_tol=1e-5, pseudo_max_iter=3000), case)
    span = np.ptp(ref, axis=0)
    err = {}
    for tol in (1e-2, 1e-3):
        F = _torsion_history(_solver(registry, case, pseudo_tol=tol), case)
        err[tol] = (np.abs(F - ref).max(axis=0) / span).max()
    print("largest force error over its range:", err)
    assert err[1e-2] < 5e-3 and err[1e-3] < 1e-3 and err[1e-3] < err[1e-2]


def test_a_supersonic_free_stream_converges_with_lift_below_ackeret_s(registry, case):
    """The experiment has points up to M 1.14 and the solver must run to M 1.2: at M 1.2 and 1 deg
    the steady state converges, and the wing's lift is positive and below the two-dimensional
    supersonic thin-aerofoil value 4 alpha / sqrt(M^2 - 1) (Ackeret), which a finite swept wing
    with subsonic leading edges does not reach (measured on the small grid: 0.072 against 0.105)."""
    sol = _solver(registry, case, mach=1.2, alpha0=1.0, steady_cache=False)
    ackeret = 4.0 * math.radians(1.0) / math.sqrt(1.2**2 - 1.0)
    assert sol.steady_info["residual_drop"] <= sol.settings["steady_drop"]
    assert 0.3 * ackeret < sol.steady_info["cl"] < ackeret


def test_a_step_that_reaches_the_pseudo_iteration_cap_is_a_warning_once_a_run(registry, case, caplog):
    """Three iterations cannot drop the residual by 1e-2: the first such step says so (once), with
    its step and drop; the step log keeps every step's count; a converging run says nothing."""
    import logging

    capped = _solver(registry, case, pseudo_max_iter=3)
    with caplog.at_level(logging.WARNING, logger="benchsuite"):
        capped.start(_setup(case))
        for n in range(1, 4):
            capped.advance(np.array([0.002 * n, 0.001 * n, 0.0, 0.0]), np.zeros(4))
    told = [r.getMessage() for r in caplog.records if "cap of 3 pseudo-iterations" in r.getMessage()]
    assert len(told) == 1 and "physical step 1 " in told[0]
    assert [n for n, _ in capped.step_log] == [3, 3, 3] and all(d > 1e-2 for _, d in capped.step_log)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="benchsuite"):
        small = _solver(registry, case)
        small.start(_setup(case))
        small.advance(np.array([0.002, 0.001, 0.0, 0.0]), np.zeros(4))
    assert not [r for r in caplog.records if "pseudo-iterations" in r.getMessage()]
    assert small.step_log[0][0] < 300 and small.step_log[0][1] <= 1e-2


def test_a_coupled_run_resumes_in_a_fresh_solver_bit_for_bit(registry, case, tmp_path):
    """A coupled HLM4 run of 12 steps stopped after its save at step 6 goes on in a new solver
    instance (as a later process would: the state comes from the pickled checkpoint) and ends where
    the uninterrupted run does, bit for bit (benchsuite.resume)."""
    from benchsuite.resume import RunCheckpoint
    from benchsuite.simulate import simulate

    args = dict(vstar=0.37, n_per_period=N_PER_PERIOD, periods=12 / N_PER_PERIOD,
                q0=np.array([0.002, 0.0, 0.0, 0.0]), qdot0=np.zeros(4))
    whole = simulate(case, _solver(registry, case), "hlm4", **args)

    def stop(k, total, e, counters):
        if k == 8:
            raise KeyboardInterrupt

    path = tmp_path / "run.pkl"
    with pytest.raises(KeyboardInterrupt):
        simulate(case, _solver(registry, case), "hlm4", **args, on_step=stop,
                 checkpoint=RunCheckpoint(path, "k", every_steps=6))
    part = simulate(case, _solver(registry, case), "hlm4", **args, checkpoint=RunCheckpoint(path, "k", every_steps=6))
    assert part.extra["resumed_at_step"] == 6 and not path.exists()
    np.testing.assert_array_equal(part.q, whole.q)
    np.testing.assert_array_equal(part.F, whole.F)
    assert part.fluid_solves == whole.fluid_solves and part.pseudo_iterations == whole.pseudo_iterations
