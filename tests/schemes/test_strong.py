"""The strongly coupled reference ``gs-aitken`` (``benchsuite_plugins.schemes.strong``)."""

import math

import numpy as np
import pytest

from benchsuite.plugins import default_registry
from benchsuite.simulate import build_scheme, make_solver, resolve_case, simulate
from benchsuite.structure import initial_state, structure_from_case, typical_section
from helpers import NoAero, observed_order




def _run(n_per_period=50, steps=60, **kw):
    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    st = structure_from_case(c)
    q0, qd0 = initial_state(c)
    vf, wf = flow.reference_flutter(c, 0.0)
    cls = default_registry().scheme("gs-aitken")
    dt = 2 * math.pi / wf / n_per_period
    sch, used = build_scheme(cls, st, flow, 0.9 * vf, dt, q0, qd0, c)
    if kw:
        sch = cls(sch.A, sch.B, flow, dt, sch.E, sch.F, **kw)
    solves0 = flow.counters.fluid_solves
    for _ in range(steps):
        sch.step()
    return sch, flow, flow.counters.fluid_solves - solves0


def test_contract():
    cls = default_registry().scheme("gs-aitken")
    assert cls.fluid_solves_per_step is None
    assert cls.order == 2
    assert cls.rtol == 1e-10


def test_observed_order_is_that_of_the_trapezoidal_rule():
    """Measured slope 2.00 (N = 50..400, V* = 0.9 V_f, typical section, theodorsen)."""
    slope, errs = observed_order("gs-aitken")
    assert abs(slope - 2.0) < 0.25, (slope, errs)


def test_subiterations_converge_to_tolerance_and_are_counted():
    sch, flow, solves = _run()
    assert sch.unconverged_steps == 0
    assert max(sch.residuals) <= sch.rtol
    assert len(sch.subiterations) == 60
    assert min(sch.subiterations) >= 2                     # it does iterate
    assert solves == sch.total_subiterations               # one fluid advance per sub-iteration


def test_tighter_tolerance_costs_more_subiterations():
    loose, _, _ = _run(steps=20, rtol=1e-6)
    tight, _, _ = _run(steps=20, rtol=1e-12)
    assert max(tight.residuals) <= 1e-12 and max(loose.residuals) <= 1e-6
    assert tight.total_subiterations > loose.total_subiterations


def test_converges_to_the_fixed_point_of_the_coupled_step():
    """The converged step solves X = T(F(X)) with T the trapezoidal rule and F the flow advance to X;
    the flow is linear, so the fixed point is found directly by probing it, and must match."""
    sch, flow, _ = _run(steps=5)
    E_n, F_n = sch.E.copy(), sch.F.copy()
    token = flow.checkpoint()
    n = len(E_n)

    def F_of(X):
        flow.restore(token)
        return flow.advance(X[: n // 2], X[n // 2:])

    F_zero = F_of(np.zeros(n))
    G = np.column_stack([F_of(e) - F_zero for e in np.eye(n)])
    h, A, B, I = sch.dt, sch.A, sch.B, np.eye(n)
    # (I - h/2 A) X = (I + h/2 A) E_n + h/2 B (F_n + F_zero + G X)
    X = np.linalg.solve(I - 0.5 * h * A - 0.5 * h * B @ G,
                        (I + 0.5 * h * A) @ E_n + 0.5 * h * B @ (F_n + F_zero))
    flow.restore(token)
    sch.step()
    np.testing.assert_allclose(sch.E, X, rtol=1e-9, atol=1e-15)


def test_aero_off_is_trapezoidal_rule():
    st = typical_section(-0.2, 0.1, 0.24, 0.4, 20.0)
    A, B = st.state_space()
    flow = NoAero()
    flow.start(type("R", (), {"structure": st})())
    E0 = np.array([0.001, 0.0, 0.0, 0.01])
    sch = default_registry().scheme("gs-aitken")(A, B, flow, 0.05, E0, np.zeros(2))
    I, h = np.eye(4), 0.05 * A
    R = np.linalg.solve(I - 0.5 * h, I + 0.5 * h)
    E = E0.copy()
    for _ in range(20):
        sch.step()
        E = R @ E
        np.testing.assert_allclose(sch.E, E, rtol=1e-12, atol=1e-17)
    assert sch.unconverged_steps == 0


@pytest.mark.parametrize("n", [4, 10])
def test_stable_at_few_steps_per_period(n):
    """Measured: a 60-period run at V* = 0.9 V_f decays down to the harness minimum N = 4."""
    c = resolve_case("typical-section")
    flow = make_solver(c, "theodorsen")
    vf, _ = flow.reference_flutter(c, 0.0)
    r = simulate(c, flow, "gs-aitken", vstar=0.9 * vf, n_per_period=n, periods=60)
    a = np.max(np.abs(np.hstack([r.q, r.qdot])), axis=1)
    assert r.status == "ok" and a[-5 * n:].max() < a[-10 * n:-5 * n].max()
