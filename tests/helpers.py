"""Shared test utilities (thin wrappers over benchsuite.verification)."""

from benchsuite.verification import exact_error, observed_order as _observed_order


def observed_order(scheme, ns=(50, 100, 200, 400), settings=None, case="typical-section", vfrac=0.9, periods=4.0):
    """``(slope, errors)`` of the largest error over the run against 1/N."""
    r = _observed_order(scheme, ns, case=case, settings=settings, vstar_fraction=vfrac, periods=periods)
    return r.observed_order, r.errors


__all__ = ["exact_error", "observed_order"]


import numpy as np

from benchsuite.api import FlowSolver


class NoAero(FlowSolver):
    """A flow that returns zero force: the coupled problem is the structure alone.

    It counts its advances and remembers the last boundary state it was given.
    """

    name = "no-aero"

    def prepare(self, case, mach):
        pass

    def start(self, run):
        self.n = run.structure.n_dof
        self.last = None
        return np.zeros(self.n)

    def advance(self, q, qdot):
        self.counters.fluid_solves += 1
        self.last = (np.array(q), np.array(qdot))
        return np.zeros(self.n)

    def checkpoint(self):
        return None

    def restore(self, token):
        pass


__all__ += ["NoAero"]


def decays_at(scheme: str, n: int, vstar_fraction: float = 0.9, periods: float = 60, case: str = "typical-section") -> bool:
    """Whether a run at ``vstar_fraction`` V_f stays bounded and its max |E| over the last 5 periods
    is below that over the 5 before (the decay-only stability check of the scheme tests)."""
    from benchsuite.simulate import make_solver, resolve_case, simulate

    c = resolve_case(case)
    flow = make_solver(c, "theodorsen")
    vf, _ = flow.reference_flutter(c, 0.0)
    with np.errstate(all="ignore"):
        r = simulate(c, flow, scheme, vstar=vstar_fraction * vf, n_per_period=n, periods=periods)
    if r.status != "ok":
        return False
    a = np.max(np.abs(np.hstack([r.q, r.qdot])), axis=1)
    return a[-5 * n:].max() < a[-10 * n:-5 * n].max()


__all__ += ["decays_at"]


def stopping_at(k: int, real):
    """``real`` that raises ``RuntimeError("stopped")`` at its ``k``-th call (a search stopped part
    way); ``calls`` on it counts the calls."""
    calls = []

    def wrapped(*a, **kw):
        calls.append(1)
        if len(calls) == k:
            raise RuntimeError("stopped")
        return real(*a, **kw)

    wrapped.calls = calls
    return wrapped
