"""The exact stability check on the linear flow: the one-step map's spectral radius (issue 19).

Independent references: the monolithic system's eigenvalues (``theodorsen.monolithic_matrix``, the
continuous coupled system) for the radius as N grows, and long runs of ``simulate`` for the growth
the radius predicts where it exceeds one.  Pinned: HLM2 on Isogai's case (theodorsen) at 0.9 V_f is
bounded from N = 9 (issue 19's direct run: N = 9 decays at sigma = -0.06).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchsuite.api import CouplingScheme
from benchsuite.linear_stability import LINEAR_RTOL, one_step_map, spectral_stability_limit
from benchsuite.plugins import default_registry
from benchsuite.simulate import make_solver, resolve_case, simulate, time_step
from benchsuite.structure import structure_from_case

SCHEMES = default_registry().names("schemes")


@pytest.fixture(scope="module")
def isogai():
    case = resolve_case("isogai-a")
    flow = make_solver(case, "theodorsen")
    vf, _ = flow.reference_flutter(case, case.mach)
    return case, flow, 0.9 * vf


@pytest.mark.parametrize("case_name", ["isogai-a", "typical-section"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_radius_tends_to_the_monolithic_systems_decay(scheme, case_name):
    """At N = 200 the radius is ``exp(max Re lambda(S) dt)`` of the continuous coupled system (a lag
    state's real eigenvalue on typical-section, the flutter mode's on Isogai's case), to the scheme's
    order: within 0.5 % in the exponent for second order and above, 20 % for first order."""
    case = resolve_case(case_name)
    flow = make_solver(case, "theodorsen")
    vf, _ = flow.reference_flutter(case, case.mach)
    cls = default_registry().scheme(scheme)
    m = one_step_map(case, flow, cls, 200, 0.9 * vf)
    assert m.linear, f"{scheme}: fit residual {m.residual:.2e}"
    S = flow.monolithic_matrix(case, structure_from_case(case), 0.9 * vf)
    sigma = float(np.max(np.linalg.eigvals(S).real))
    got = math.log(m.spectral_radius) / time_step(case, flow, 200)
    assert got == pytest.approx(sigma, rel=0.005 if cls.order >= 2 else 0.2)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_radius_predicts_the_growth_of_a_long_run(scheme, isogai):
    """Below the spectral limit a run grows over its second half by ``rho ** steps`` (to 25 %); at the
    limit it decays.  The run knows nothing of the map: it is ``simulate`` as a user calls it."""
    case, flow, v = isogai
    cls = default_registry().scheme(scheme)
    limit = spectral_stability_limit(case, flow, cls, v, range(max(cls.min_steps_per_period, 4), 41))
    assert limit is not None
    r = simulate(case, flow, scheme, vstar=v, n_per_period=limit, periods=40)
    amp = np.max(np.abs(np.hstack([r.q, r.qdot])), axis=1)
    assert r.status == "ok" and amp[-limit:].max() < amp[:limit].max()
    n = limit - 1
    if n < max(cls.min_steps_per_period, 4):
        return
    rho = one_step_map(case, flow, cls, n, v).spectral_radius
    assert rho > 1.0
    steps = min(2 * int(math.log(1e3) / math.log(rho)) + 2, 40_000)
    r = simulate(case, flow, scheme, vstar=v, n_per_period=n, periods=steps / n, divergence_factor=1e300)
    amp = np.max(np.abs(np.hstack([r.q, r.qdot])), axis=1)
    half = len(amp) // 2
    predicted = rho ** (len(amp) - 1 - half)
    if predicted < 100:           # CA-R-K's and CPS's radii lie within 4e-4 of 1 there: too slow for here
        pytest.skip(f"{scheme}: rho - 1 = {rho - 1:.1e} at N = {n} grows too slowly for a fast test")
    measured = amp[-n:].max() / amp[half - n:half].max()
    assert measured == pytest.approx(predicted, rel=0.25)


def test_hlm2_is_stable_from_nine_steps_a_period_on_isogai(isogai):
    case, flow, v = isogai
    hlm2 = default_registry().scheme("hlm2")
    assert spectral_stability_limit(case, flow, hlm2, v, range(4, 41)) == 9


def test_a_nonlinear_scheme_is_told_apart():
    """A scheme whose step is not linear in its state gets no radius: its fit leaves a residual."""

    class Saturating(CouplingScheme):
        name, order, history = "test-saturating", 1, 1

        def _step_impl(self):
            E = self.E + self.dt * self.f(self.E, self.F)
            E = 0.05 * np.tanh(E / 0.05)                       # saturates: not linear
            return E, self.advance_flow(E)

    case = resolve_case("typical-section")
    flow = make_solver(case, "theodorsen")
    m = one_step_map(case, flow, Saturating, 40, 0.3)
    assert not m.linear and m.residual > LINEAR_RTOL


def test_the_sweeps_stability_limit_is_the_spectral_one_for_every_scheme(tmp_path, isogai):
    """The sweep's run-based stability limit (the sub-critical run bounded, the paper's sense) against
    the exact check: at every N its scan tested, each scheme's verdict is ``rho(T) < 1``, so its limit
    is where the spectral radius crosses one (isogai-a on theodorsen: all fourteen schemes agree)."""
    from benchsuite.executors import SerialExecutor
    from benchsuite.store import ResultsStore
    from benchsuite.sweep import make_plan, run_sweep

    case, flow, v = isogai
    reg = default_registry()
    plan = make_plan(case, "theodorsen", "all", [40, 75, 100, 200], tables="stability")
    out = run_sweep(plan, ResultsStore(tmp_path), SerialExecutor())
    disagree = []
    for scheme, ss in out.analysis.stability.items():
        assert ss.bounded_status == "done", scheme
        cls = reg.scheme(scheme)
        for n, label, vv, cfg, rec, passed, why in ss.bounded_trail:
            assert vv == pytest.approx(v)
            rho = one_step_map(case, flow, cls, n, vv).spectral_radius
            if passed != (rho < 1.0):
                disagree.append(f"{scheme} N={n}: run {'bounded' if passed else why}, rho = {rho:.6f}")
        limit, below, _ = ss.stability()
        assert limit is not None and one_step_map(case, flow, cls, limit, v).spectral_radius < 1.0
    assert not disagree, "\n".join(disagree)


@pytest.mark.parametrize("scheme, n", [("hlm2", 5), ("ealm2", 6), ("ca-rk", 4), ("hlm4", 6), ("ialm2", 5)])
def test_a_diverging_run_s_tail_mode_is_the_one_step_map_s_largest_eigenvalue(scheme, n, isogai):
    """The report names the mode that grows in a run that diverged too soon for a fit
    (:func:`benchsuite.analysis.tail_mode`, two poles from the last steps of the coordinate that grew
    most): far below the scheme's limit, that is the one-step map's eigenvalue of largest modulus,
    its modulus a step and its angle a step (the map knows nothing of the run); HLM4 at N = 6 turns at
    pi / dt (the eigenvalue -4.42), IALM2 at N = 5 at 2.60 a step."""
    from benchsuite.analysis import tail_mode

    case, flow, v = isogai
    cls = default_registry().scheme(scheme)
    m = one_step_map(case, flow, cls, n, v)
    lam = m.eigenvalues[np.argmax(np.abs(m.eigenvalues))]
    assert abs(lam) > 1.2
    r = simulate(case, flow, scheme, vstar=v, n_per_period=n, periods=30.0 / n, divergence_factor=1e300)
    got = tail_mode(r.t, r.q)
    dt = time_step(case, flow, n)
    assert got["dt"] == pytest.approx(dt, rel=1e-12)
    assert got["growth_per_sample"] == pytest.approx(abs(lam), rel=1e-4)
    assert got["omega"] * dt == pytest.approx(abs(np.angle(lam)), abs=1e-4)
