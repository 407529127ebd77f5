r"""The stability criterion of one run and the scan in N that finds a scheme's stability limit.

:func:`verdict` judges one stability run against the converged growth rate (the band of the
package notes, :mod:`benchsuite.sweep`); :class:`StabilityScan` turns verdicts into the next N to
run and, in the end, the smallest N that passes.  Both are pure functions of what they are fed, so
a report replays them from stored runs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from benchsuite.api import BenchsuiteError
from benchsuite.store import Record


FAILED = object()   # a unit that failed and left no record


def is_failed(rec: Any) -> bool:
    """Whether a lookup answer is a failed unit (the sentinel, or a stored record of a failure)."""
    return rec is FAILED or (isinstance(rec, Record) and rec.status == "failed")


def least_damped_oscillatory(S: np.ndarray) -> tuple[float, float]:
    """``(growth_rate, frequency)`` of the oscillatory eigenvalue of ``S`` with the largest real part."""
    lam = np.linalg.eigvals(np.asarray(S, float))
    osc = lam[np.abs(lam.imag) > 1e-8 * max(1.0, float(np.max(np.abs(lam))))]
    if osc.size == 0:
        raise BenchsuiteError("the coupled linear system has no oscillatory mode")
    k = int(np.argmax(osc.real))
    return float(osc[k].real), float(abs(osc[k].imag))


def verdict(run: dict | None, conv: tuple[float, float], scale: float, tol: float, tol_damping: float) -> tuple[bool, str]:
    """Whether one stability run passes (see the notes of :mod:`benchsuite.sweep`), and why not.

    ``conv = (sigma_c, omega_c)``; the run passes when it did not diverge and
    ``sigma_c - tol_damping * scale <= sigma <= sigma_c + tol * scale``.
    """
    if run is None:
        return False, "no result"
    if run.get("status") != "ok":
        return False, f"diverged ({run.get('reason') or 'unbounded'})"
    g, w = run.get("growth_rate"), run.get("frequency")
    if g is None or not math.isfinite(g):
        return False, "no oscillatory response could be identified"
    sc = conv[0]
    if abs(sc) < 1e-12 * max(1.0, abs(conv[1])):
        sc = 0.0
    seen = f"σ = {g:+.4g} at ω = {w:.4g}" if w is not None and math.isfinite(w) else f"σ = {g:+.4g}"
    if g > sc + tol * scale:
        return False, f"{seen}: above the band's top σ_c + {tol * scale:.3g} = {sc + tol * scale:+.4g} (grows, or decays too slowly)"
    if g < sc - tol_damping * scale:
        return False, f"{seen}: below the band's bottom σ_c − {tol_damping * scale:.3g} = {sc - tol_damping * scale:+.4g} (over-damped)"
    return True, ""


def bounded_verdict(run: dict | None) -> tuple[bool, str]:
    """Whether a run stays bounded (the paper's stability, its Figs. 7-8): it did not diverge and its
    fastest-growing significant mode does not grow (``sigma <= 0``); else why, with the growing mode's
    frequency, so that a parasitic mode is told from the flutter mode."""
    if run is None:
        return False, "no result"
    if run.get("status") != "ok":
        w = run.get("frequency")
        at = f" (ω = {w:.4g})" if w is not None and math.isfinite(w) else ""
        return False, f"diverged{at} ({run.get('reason') or 'unbounded'})"
    g, w = run.get("growth_rate"), run.get("frequency")
    if g is None or not math.isfinite(g):
        return False, "no oscillatory response could be identified"
    if g > 0.0:
        return False, f"grows: σ = {g:+.4g} at ω = {w:.4g}"
    return True, ""


class StabilityScan:
    """The smallest N that passes, by scanning a geometric grid of N and bisecting.

    The grid runs from ``n_min`` up by ``ratio`` to ``n_max``.  A pass counts once the next grid
    point passes too (a confirmation against isolated lucky passes); the limit is then bisected
    between the last failing N and the passing grid point, and where the confirming grid point lies
    at most ``DENSE_SPAN`` above the limit, every N between them is tested as well, so that the limit
    :meth:`claimed` (the N from which every tested N passes) is a claim about each N up to the
    confirmation.  Everything is a pure function of the
    verdicts fed so far, so a report can replay it from stored runs.
    """

    #: the widest span between a limit and its confirming grid point whose every N is tested
    DENSE_SPAN = 12

    def __init__(self, n_min: int, n_max: int, ratio: float = 1.5) -> None:
        n_min, n_max = max(1, int(n_min)), max(1, int(n_max))
        grid, n = [], n_min
        while n < n_max:
            grid.append(n)
            n = max(n + 1, math.ceil(n * ratio))
        grid.append(max(n_max, n_min))
        self.grid = grid
        self.verdicts: dict[int, bool] = {}
        self.limit: int | None = None
        self.below: int | None = None
        self.done = False

    def feed(self, n: int, passed: bool) -> None:
        self.verdicts[int(n)] = bool(passed)

    def next_n(self) -> int | None:
        """The N whose verdict is needed next; ``None`` once the limit is known (then see ``limit``, ``below``)."""
        v, grid = self.verdicts, self.grid
        last_fail: int | None = None
        k = 0
        while k < len(grid):
            n = grid[k]
            if n not in v:
                return n
            if not v[n]:
                last_fail, k = n, k + 1
                continue
            if k + 1 < len(grid):
                m = grid[k + 1]
                if m not in v:
                    return m
                if not v[m]:
                    last_fail, k = m, k + 2
                    continue
            lo, hi = last_fail, n
            while lo is not None and hi - lo > 1:
                mid = (lo + hi) // 2
                if mid not in v:
                    return mid
                if v[mid]:
                    hi = mid
                else:
                    lo = mid
            # a limit is a claim about every N above it: where the grid point that confirmed it lies at
            # most DENSE_SPAN above it, every N between them is tested too (claimed() then takes the N
            # from which every tested N passes); wider spans, at large N, cost too many runs
            top = grid[k + 1] if k + 1 < len(grid) else n
            if top - hi <= self.DENSE_SPAN:
                for m in range(hi + 1, top):
                    if m not in v:
                        return m
            return self._finish(hi, lo)
        return self._finish(None, grid[-1])

    def _finish(self, limit: int | None, below: int | None) -> None:
        self.limit, self.below, self.done = limit, below, True
        return None

    def claimed(self) -> tuple[int | None, int | None, list[int]]:
        """``(limit, below, passing_below)``: a limit is a claim about every N above it, so it is the
        smallest tested N from which every tested N passes (``None`` where the largest fails); ``below``
        the largest tested N under it (it fails); ``passing_below`` the tested N under the limit that
        pass (passing is not monotone there)."""
        ns = sorted(self.verdicts)
        limit = None
        for n in reversed(ns):
            if not self.verdicts[n]:
                break
            limit = n
        if limit is None:
            return None, (ns[-1] if ns else None), [n for n in ns if self.verdicts[n]]
        under = [n for n in ns if n < limit]
        return limit, (under[-1] if under else None), [n for n in under if self.verdicts[n]]
