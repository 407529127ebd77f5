"""The flow solvers' side of dual time stepping that does not depend on the dimension: the settings
both take, their checks, the steady start-up from the free stream, and the steady-state cache.

The kernels objects of both solvers offer the same small protocol: ``fill(*W)``, ``take_bad()``,
``begin_pseudo(cfl)`` and ``pseudo_iteration(cfl) -> RMS residual``; the loops here drive them.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Callable

import numpy as np

from benchsuite.api import BenchsuiteError, FlowSolver, Setting
from benchsuite.progress import note
from benchsuite_plugins.flow.fv.dual_time import load_steady, save_steady
from benchsuite_plugins.flow.fv.taichi_setup import cache_dir, planned_threads, taichi_arch, taichi_threads

log = logging.getLogger("benchsuite")

__all__ = ["DualTimeSolver", "FlowDivergedError", "cached_steady", "check_settings", "common_settings",
           "steady_iterations"]


class FlowDivergedError(BenchsuiteError):
    """The flow solution failed: negative density or pressure, a non-finite or growing residual,
    or a steady state that does not converge."""


def common_settings(solver: str, pseudo_max_iter: int, steady_drop: float, steady_max_iter: int) -> dict[str, Setting]:
    """The settings of the JST discretisation and of dual time stepping that both solvers take, with
    each solver's own defaults where they differ."""
    return {
        "alpha0": Setting(0.0, "mean angle of attack, degrees (free-stream direction)"),
        "k2": Setting(0.5, "JST second-difference coefficient kappa2"),
        "k4": Setting(1.0 / 32.0, "JST fourth-difference coefficient kappa4"),
        "pseudo_tol": Setting(1.0e-2, "pseudo-time convergence: drop of the unsteady residual per step"),
        "pseudo_max_iter": Setting(pseudo_max_iter, "cap on pseudo-iterations per physical step"),
        "steady_drop": Setting(steady_drop, "steady state: residual drop"),
        "steady_max_iter": Setting(steady_max_iter, "steady state: cap on iterations (not reaching the drop is an error)"),
        "steady_cache": Setting(True, f"keep steady solutions on disk under $BENCHSUITE_CACHE_DIR/{solver}"),
        # came after stored results; on the CPU, the default, the numerics are unchanged
        "arch": Setting("cpu", "Taichi backend: cpu, or cuda where a CUDA device exists (a process runs on one; "
                               "never needed by the tests)", ("cpu", "cuda"), keyed_at_default=False),
    }


def check_settings(solver: str, s: dict) -> None:
    """One clear error for settings no run can use."""
    if s["cfl"] <= 0 or s.get("smoothing", 0.0) < 0 or s["k2"] < 0 or s["k4"] < 0:
        raise BenchsuiteError(f"{solver}: cfl must be positive and smoothing, k2, k4 non-negative")
    if not (0 < s["pseudo_tol"] < 1) or s["pseudo_max_iter"] < 1:
        raise BenchsuiteError(f"{solver}: pseudo_tol must lie in (0, 1) and pseudo_max_iter be >= 1")


def steady_iterations(kernels, Winf, cfl: float, drop: float, max_iter: int, where: str,
                      every: int = 500) -> tuple[int, float, float]:
    """Pseudo-time iterations from the free stream ``Winf`` until the residual falls by ``drop``:
    ``(iterations, residual, initial residual)``; :class:`FlowDivergedError` when a state turns
    unphysical or non-finite, or the cap is reached first.  ``where`` names the solver and the
    condition in the messages; a progress note every ``every`` iterations."""
    k = kernels
    k.fill(*Winf)
    k.take_bad()
    k.begin_pseudo(cfl)
    r0 = None
    it = 0
    r = float("nan")
    for it in range(1, int(max_iter) + 1):
        r = k.pseudo_iteration(cfl)
        if r0 is None:
            r0 = r
        if k.take_bad() or not math.isfinite(r):
            raise FlowDivergedError(f"{where}: steady state diverged at iteration {it}")
        if r <= drop * r0:
            return it, r, r0
        if it % every == 0:
            note(f"{where}: steady state, iteration {it}: residual drop {r / r0:.2e} (target {drop:.0e})")
    raise FlowDivergedError(
        f"{where}: steady state reached a residual drop of {r / r0:.2e} in {it} iterations, "
        f"not {drop:.0e} (raise steady_max_iter or lower steady_drop)"
    )


def cached_steady(path: Path, shape: tuple[int, ...], enabled: bool,
                  compute: Callable[[], tuple[np.ndarray, dict]]) -> tuple[np.ndarray, dict]:
    """A steady state from the cache file ``path`` (when ``enabled`` and one of ``shape`` is there;
    its info gains ``cached: True``), else ``compute()``'d and, when ``enabled``, saved."""
    hit = load_steady(path, shape) if enabled else None
    if hit is not None:  # (an unreadable entry or one of another shape is recomputed)
        U, info = hit
        return U, dict(info, cached=True)
    U, info = compute()
    if enabled:
        save_steady(path, U, info)
    return U, dict(info, cached=False)


class DualTimeSolver(FlowSolver):
    """What a dual-time flow solver's adapter shares: the steady start-up through the cache.

    A subclass has ``kernels`` (the protocol of the module notes, with ``U`` and ``primitives``),
    ``steady_key()``, ``steady_shape()`` and ``_converge_steady() -> (U, info)``."""

    @classmethod
    def planned_threads(cls, budget: int, settings: dict | None = None) -> int:
        """Taichi's CPU threads in a worker given ``budget`` cores (:func:`~taichi_setup.planned_threads`);
        1 on CUDA (the device does the work: runs there are compared with runs there)."""
        if (settings or {}).get("arch") == "cuda":
            return 1
        return planned_threads(budget)

    def threads(self) -> int:
        """The CPU threads Taichi runs this process's kernels on (1 on CUDA, as :meth:`planned_threads`)."""
        return (taichi_threads() or 1) if taichi_arch() in (None, "cpu") else 1

    def steady_state(self) -> dict:
        """Converge (or load from ``$BENCHSUITE_CACHE_DIR/<solver>/``) the steady start; returns its info."""
        path = cache_dir() / self.name / f"steady-{self.steady_key()}.npy"
        self._steady_U, self.steady_info = cached_steady(path, self.steady_shape(), self.settings["steady_cache"],
                                                         self._converge_steady)
        self.kernels.U.from_numpy(self._steady_U)
        self.kernels.primitives(0, 0.0)
        return self.steady_info

    def log_step(self, n_it: int, r: float, r0: float) -> None:
        """Keep a physical step's pseudo-iterations and residual drop in ``step_log``; the first step
        of a run (``self._run``) that reached ``pseudo_max_iter`` short of ``pseudo_tol`` is a warning
        (once a run): its steps are not converged in pseudo time, so they lag the motion."""
        s = self.settings
        drop = r / r0
        self.step_log.append((n_it, drop))
        if n_it >= int(s["pseudo_max_iter"]) and drop > s["pseudo_tol"] and not self._run.get("capped"):
            self._run["capped"] = len(self.step_log)
            log.warning("%s: physical step %d reached the cap of %d pseudo-iterations with its residual down by "
                        "%.2g, not %g (pseudo_tol): the run's steps are not converged in pseudo time; raise "
                        "pseudo_max_iter or use the multigrid", self.name, len(self.step_log),
                        int(s["pseudo_max_iter"]), drop, s["pseudo_tol"])
