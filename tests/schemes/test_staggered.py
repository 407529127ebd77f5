"""The staggered procedures CSS, CPS, ISS, IPS (``benchsuite_plugins.schemes.staggered``)."""

import math

import numpy as np
import pytest

from benchsuite.plugins import default_registry
from benchsuite.simulate import build_scheme, make_solver, resolve_case, simulate
from benchsuite.structure import initial_state, structure_from_case, typical_section
from helpers import NoAero, decays_at, observed_order

STAGGERED = ["css", "cps", "iss", "ips"]




def _no_aero_scheme(name, dt=0.05):
    st = typical_section(-0.2, 0.1, 0.24, 0.4, 20.0)
    A, B = st.state_space()
    flow = NoAero()
    flow.start(type("R", (), {"structure": st})())
    E0 = np.array([0.001, 0.0, 0.0, 0.01])
    return default_registry().scheme(name)(A, B, flow, dt, E0, np.zeros(2)), A, E0, flow


@pytest.mark.parametrize("name", STAGGERED)
def test_registered_with_contract(name):
    cls = default_registry().scheme(name)
    assert cls.fluid_solves_per_step == 1
    assert cls.history == 1
    assert cls.family == "staggered"


@pytest.mark.parametrize("name", STAGGERED)
def test_observed_order_matches_declared(name):
    """Typical section, theodorsen, V* = 0.9 V_f: slope of log(max error) vs log(1/N), N = 50..400.

    Measured: css 2.00, cps 0.94, iss 1.96, ips 2.06.
    """
    cls = default_registry().scheme(name)
    slope, errs = observed_order(name)
    assert abs(slope - cls.order) < 0.25, (slope, errs)
    assert errs[-1] < errs[0]


@pytest.mark.parametrize("name", ["css", "cps"])
def test_aero_off_is_trapezoidal_rule(name):
    """With F = 0, CSS and CPS are the trapezoidal rule on E' = A E."""
    sch, A, E0, _ = _no_aero_scheme(name)
    I, h = np.eye(4), sch.dt * A
    R = np.linalg.solve(I - 0.5 * h, I + 0.5 * h)
    E = E0.copy()
    for _ in range(20):
        sch.step()
        E = R @ E
        np.testing.assert_allclose(sch.E, E, rtol=1e-12, atol=1e-17)


@pytest.mark.parametrize("name", ["iss", "ips"])
def test_aero_off_half_levels_are_trapezoidal_rule(name):
    """With F = 0, ISS / IPS carry the trapezoidal rule on the half levels S_k+1/2 from the trapezoidal
    half step S_1/2, and report E_n = (S_n-1/2 + S_n+1/2) / 2."""
    sch, A, E0, _ = _no_aero_scheme(name)
    I, h = np.eye(4), sch.dt * A
    R = np.linalg.solve(I - 0.5 * h, I + 0.5 * h)
    S = np.linalg.solve(I - 0.25 * h, (I + 0.25 * h) @ E0)
    for _ in range(20):
        sch.step()
        S_new = R @ S
        np.testing.assert_allclose(sch.S_half[-1], S_new, rtol=1e-12, atol=1e-17)
        np.testing.assert_allclose(sch.E, 0.5 * (S + S_new), rtol=1e-12, atol=1e-17)
        S = S_new


def test_predictors_are_taylor_extrapolations():
    """The state handed to the fluid: ISS leads the newest half level by dt/2, IPS the one before by
    3 dt/2, both with a = (q'_k - q'_k-1) / dt; CSS leads E_n by dt."""
    for name, lead, idx in [("iss", 0.5, -1), ("ips", 1.5, -2)]:
        sch, A, E0, flow = _no_aero_scheme(name)
        for _ in range(3):
            sch.step()
        S_k, S_km = sch.S_half[idx], sch.S_half[idx - 1]
        sch.step()
        tau, dt = lead * sch.dt, sch.dt
        a = (S_k[2:] - S_km[2:]) / dt
        np.testing.assert_allclose(flow.last[0], S_k[:2] + tau * S_k[2:] + 0.5 * tau * tau * a, rtol=1e-13)
        np.testing.assert_allclose(flow.last[1], S_k[2:] + tau * a, rtol=1e-13)
    sch, A, E0, flow = _no_aero_scheme("css")
    sch.step()
    E_prev = sch.E.copy()
    sch.step()
    E_n = sch.E.copy()
    sch.step()
    dt = sch.dt
    np.testing.assert_allclose(flow.last[0], E_n[:2] + dt * E_n[2:] + 0.5 * dt * (E_n[2:] - E_prev[2:]), rtol=1e-13)
    np.testing.assert_allclose(flow.last[1], 2.0 * E_n[2:] - E_prev[2:], rtol=1e-13)


@pytest.mark.parametrize("name", STAGGERED)
def test_one_fluid_solve_per_step(name):
    r = simulate("typical-section", "theodorsen", name, vstar=0.3, n_per_period=40, periods=2)
    assert r.status == "ok"
    assert r.startup_fluid_solves == 0
    assert r.fluid_solves == len(r.t) - 1


def test_ips_fluid_advance_does_not_need_the_concurrent_structure_update():
    """IPS is parallel: the state the fluid is driven to in step n depends only on half levels the
    structure had before step n - 1's update; changing the newest half level leaves it unchanged."""
    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    st = structure_from_case(c)
    q0, qd0 = initial_state(c)
    vf, wf = flow.reference_flutter(c, 0.0)
    sch, _ = build_scheme(default_registry().scheme("ips"), st, flow, 0.9 * vf, 2 * math.pi / wf / 40, q0, qd0, c)
    for _ in range(3):
        sch.step()
    pred = sch._predictor()
    sch.S_half[-1] = sch.S_half[-1] + 1.0
    np.testing.assert_array_equal(sch._predictor(), pred)


def test_stability_limits_at_0p9_vf():
    """Smallest N (steps per flutter period) at which a 60-period run at V* = 0.9 V_f decays.

    Measured with this criterion (max |E| over the last 5 periods below that over the 5 before):
    css 11, cps 10, iss 8, ips 15.
    """
    decays = decays_at

    for name, n_min in {"css": 11, "cps": 10, "iss": 8, "ips": 15}.items():
        assert decays(name, n_min) and not decays(name, n_min - 1), name
