r"""The exact stability of a scheme on a linear flow model: the spectral radius of its one-step map.

On a linear flow solver (``theodorsen``) every coupling scheme that is itself linear advances the
coupled discrete state :math:`s_n` (the scheme's history levels and internal states, and the flow's
states) by one linear map, :math:`s_{n+1} = T s_n`.  The response stays bounded over any run iff
the spectral radius :math:`\rho(T) \le 1` (with the modes at :math:`|\lambda| = 1` semisimple), so
the stability limit of a scheme at a speed is the smallest N from which :math:`\rho(T) < 1`.

:math:`T` is found without knowing the scheme's formula (so that a third party's scheme is checked
alike): the state is every floating-point array of the scheme and the flow that changes from step to
step, and :math:`T` restricted to the states the runs reach is recovered from pairs
:math:`(s_k, s_{k+1})` of several runs from random states by least squares, which is exact on exact
linear data (dynamic-mode decomposition, Schmid, J. Fluid Mech. 656, 2010, sec. 2; Tu et al.,
J. Comput. Dyn. 1(2), 2014, "exact DMD").  A scheme that is not linear (Aitken relaxation, adaptive
sub-iterations) leaves a residual above round-off and is reported as such, not given a radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from benchsuite.api import Case, FlowSolver
from benchsuite.errors import BenchsuiteError
from benchsuite.simulate import build_scheme, time_step
from benchsuite.structure import structure_from_case

#: Relative residual of the least-squares fit above which the map is not linear.
LINEAR_RTOL = 1e-8


@dataclass(frozen=True)
class OneStepMap:
    """The one-step map of a scheme on a linear flow at one speed and N."""

    scheme: str
    n_per_period: int
    vstar: float
    eigenvalues: np.ndarray     # of T on the reached states
    residual: float             # relative residual of the fit (round-off for a linear scheme)
    states: int                 # dimension of the reached state space

    @property
    def linear(self) -> bool:
        return self.residual <= LINEAR_RTOL

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.eigenvalues))) if self.eigenvalues.size else 0.0


def _arrays(obj, prefix: str) -> dict[str, np.ndarray]:
    """Every float array of ``obj``'s attributes (and of lists or tuples of them), by name."""
    out: dict[str, np.ndarray] = {}
    for name, value in vars(obj).items():
        items = value if isinstance(value, (list, tuple)) else [value]
        for i, v in enumerate(items):
            if isinstance(v, np.ndarray) and v.dtype.kind == "f":
                out[f"{prefix}{name}[{i}]"] = v
    return out


class _State:
    """The dynamic state of a scheme and its flow: the float arrays that change from step to step."""

    def __init__(self, scheme, flow: FlowSolver, keys: list[str]) -> None:
        self.scheme, self.flow, self.keys = scheme, flow, keys

    def _all(self) -> dict[str, np.ndarray]:
        return {**_arrays(self.scheme, "scheme."), **_arrays(self.flow, "flow.")}

    def get(self) -> np.ndarray:
        arrays = self._all()
        return np.concatenate([arrays[k].ravel() for k in self.keys])

    def perturb(self, rng: np.random.Generator, scale: float) -> None:
        """Add random noise to every dynamic array, in place (the map is linear on all of them)."""
        arrays = self._all()
        for k in self.keys:
            a = arrays[k]
            a += scale * (np.abs(a).max() + 1e-3) * rng.standard_normal(a.shape)


def one_step_map(case: Case, flow: FlowSolver, scheme_cls, n_per_period: int, vstar: float, *,
                 runs: int = 4, steps: int = 16, seed: int = 0) -> OneStepMap:
    """:math:`T` of ``scheme_cls`` with the prepared linear ``flow`` at ``vstar`` and N (module notes).

    Parameters
    ----------
    runs, steps : int
        Runs from random states, and the pairs ``(s_k, s_k+1)`` recorded from each (after the
        scheme's start-up block); ``runs * steps`` must exceed the state's dimension.
    """
    structure = structure_from_case(case)
    dt = time_step(case, flow, n_per_period)
    rng = np.random.default_rng(seed)
    X, Y = [], []
    keys: list[str] | None = None
    for _ in range(runs):
        q0, qd0 = rng.standard_normal(structure.n_dof) * 1e-2, rng.standard_normal(structure.n_dof) * 1e-2
        sch, _ = build_scheme(scheme_cls, structure, flow, vstar, dt, q0, qd0, case)
        for _ in range(max(scheme_cls.history, 1) + 3):   # past the start-up block
            sch.step()
        if keys is None:                                  # the arrays that change from step to step
            before = {k: v.copy() for k, v in {**_arrays(sch, "scheme."), **_arrays(flow, "flow.")}.items()}
            sch.step()
            after = {**_arrays(sch, "scheme."), **_arrays(flow, "flow.")}
            keys = sorted(k for k in before if k in after and before[k].shape == after[k].shape
                          and not np.array_equal(before[k], after[k]))
            if not keys:
                raise BenchsuiteError(f"scheme {scheme_cls.name!r}: no state changes from step to step")
        state = _State(sch, flow, keys)
        state.perturb(rng, 1e-2)
        s = state.get()
        for _ in range(steps):
            sch.step()
            s_next = state.get()
            norm = np.linalg.norm(s)
            if not (math.isfinite(norm) and norm > 0.0 and np.all(np.isfinite(s_next))):
                break
            X.append(s / norm)
            Y.append(s_next / norm)
            s = s_next
    if not X:
        raise BenchsuiteError(f"scheme {scheme_cls.name!r}: no finite pair of states to fit the one-step map to")
    if len(X) <= X[0].size and len(X) < runs * steps:
        raise BenchsuiteError(f"scheme {scheme_cls.name!r}: the runs went non-finite before giving enough "
                              f"states ({len(X)}) to fit a map of {X[0].size} components")
    Xm, Ym = np.array(X).T, np.array(Y).T
    U, sv, Vt = np.linalg.svd(Xm, full_matrices=False)
    r = int(np.sum(sv > 1e-10 * sv[0]))
    Ur, Sr, Vr = U[:, :r], sv[:r], Vt[:r].T
    T = Ur.T @ Ym @ Vr / Sr                            # T restricted to span(X)
    residual = float(np.linalg.norm(Ym - Ur @ (T @ (Ur.T @ Xm))) / np.linalg.norm(Ym))
    return OneStepMap(scheme=scheme_cls.name, n_per_period=int(n_per_period), vstar=float(vstar),
                      eigenvalues=np.linalg.eigvals(T), residual=residual, states=r)


def spectral_stability_limit(case: Case, flow: FlowSolver, scheme_cls, vstar: float, ns) -> int | None:
    """The smallest N of ``ns`` from which (for every larger N of ``ns``) :math:`\\rho(T) < 1`;
    ``None`` where the largest N is unstable; a :class:`BenchsuiteError` where the scheme is not linear
    at the largest N (a map that stops being linear at a smaller N ends the scan there)."""
    limit = None
    for n in sorted(ns, reverse=True):
        m = one_step_map(case, flow, scheme_cls, n, vstar)
        if not m.linear:
            if limit is None:
                raise BenchsuiteError(f"scheme {scheme_cls.name!r}: its one-step map is not linear "
                                      f"(fit residual {m.residual:.2e} at N = {n}): no spectral limit")
            break                           # the limit found above holds for the N tested
        if m.spectral_radius >= 1.0:
            break
        limit = n
    return limit
