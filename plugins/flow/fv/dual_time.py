"""Dual time stepping's physical-time side, the same in any dimension, and the steady-state cache files.

A physical step solves :math:`\\frac{A}{\\Delta t}(\\phi U^{n+1} - S^n) + R(U^{n+1}) = 0` in pseudo time,
with the source :math:`S^n = c_1 U^n + c_2 U^{n-1} + c_3 U^{n-2}` and :math:`\\phi` of the BDF formula:

======================  =====================================  ============================
step                    :math:`\\phi U - S^n`                    :math:`(c_1, c_2, c_3, \\phi)`
======================  =====================================  ============================
BDF1 (first step)       :math:`U - U^n`                          ``(1, 0, 0, 1)``
BDF2                    :math:`\\tfrac32 U - 2U^n + \\tfrac12 U^{n-1}`  ``(2, -1/2, 0, 3/2)``
BDF3                    :math:`\\tfrac{11}{6} U - 3U^n + \\tfrac32 U^{n-1} - \\tfrac13 U^{n-2}`  ``(3, -3/2, 1/3, 11/6)``
trapezoidal (BDF3's     :math:`2(U - U^n) + \\Delta t\\, R(U^n)/A`    ``(2, 0, 0, 2)`` with the residual
first step)                                                      of :math:`U^n` in the source
======================  =====================================  ============================

(Hairer & Wanner, *Solving ODEs II*, sec. III.1 and V.1.)  BDF3 is started by a trapezoidal step
and a BDF2 step, whose local errors :math:`O(\\Delta t^3)` keep the start third-order.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class BDFStep:
    """The coefficients of one physical step: source ``S^n = c1 U^n + c2 U^n-1 + c3 U^n-2``, ``phi``,
    and whether it is the trapezoidal start (whose source also holds ``-dt R(U^n) / A``)."""

    c1: float
    c2: float
    c3: float
    phi: float
    trapezoidal: bool = False


def bdf_step(time_order: int, steps_done: int, have_previous: bool) -> BDFStep:
    """The step after ``steps_done`` physical steps of a run at ``time_order`` (1, 2 or 3)."""
    if time_order == 3 and steps_done >= 2:
        return BDFStep(3.0, -1.5, 1.0 / 3.0, 11.0 / 6.0)
    if time_order >= 2 and have_previous:
        return BDFStep(2.0, -0.5, 0.0, 1.5)
    if time_order == 3 and steps_done == 0:
        return BDFStep(2.0, 0.0, 0.0, 2.0, trapezoidal=True)
    return BDFStep(1.0, 0.0, 0.0, 1.0)


def save_steady(path: Path, U: np.ndarray, info: dict) -> None:
    """Write a steady state and its info atomically (``path`` and ``path.json``, each replaced whole)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npy.tmp")
    with os.fdopen(fd, "wb") as fh:
        np.save(fh, U)
    os.replace(tmp, path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".json.tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(info, fh)
    os.replace(tmp, path.with_suffix(".json"))


def load_steady(path: Path, shape: tuple[int, ...]) -> tuple[np.ndarray, dict] | None:
    """A cached steady state of ``shape`` and its info, or ``None`` (absent, unreadable, other shape)."""
    if not path.exists():
        return None
    try:
        U = np.load(path)
        info = json.loads(path.with_suffix(".json").read_text())
    except (OSError, ValueError):
        return None
    return (U, info) if U.shape == tuple(shape) else None
