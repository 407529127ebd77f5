"""The JST scheme's pieces that do not depend on the dimension: the gas, the pressure sensor, the
five-stage pseudo-time coefficients, the implicit residual smoothing's line factors, and how a
loop is split into Taichi tasks.

Jameson, Schmidt & Turkel, AIAA 81-1259 (1981); the hybrid five-stage scheme with dissipation
evaluated at stages 1, 3 and 5 and blended by ``RK5_BETA`` (Jameson, AIAA 85-0293 and 91-1596).
"""


import numpy as np
import taichi as ti

__all__ = ["GAMMA", "RK5_ALPHA", "RK5_BETA", "SERIAL_CELLS", "TASKS_PER_THREAD", "line_smoothing_factors",
           "pressure_sensor", "task_size"]

GAMMA = 1.4
RK5_ALPHA = (0.25, 1.0 / 6.0, 0.375, 0.5, 1.0)
RK5_BETA = (1.0, 0.0, 0.56, 0.0, 0.44)
SERIAL_CELLS = 25000  # grids with fewer cells run serially (waking the thread pool costs more than their work)
TASKS_PER_THREAD = 8  # flat loops: tasks per thread, for balance on a machine shared with other jobs


@ti.func
def pressure_sensor(pm: ti.f64, p0: ti.f64, pp: ti.f64) -> ti.f64:
    """JST shock sensor :math:`\\nu = |p_{+} - 2 p_0 + p_{-}| / (p_{+} + 2 p_0 + p_{-})`."""
    return ti.abs(pp - 2.0 * p0 + pm) / (pp + 2.0 * p0 + pm)


def task_size(n: int, tasks: int) -> int:
    """``block_dim`` (a power of two, Taichi's rule) giving a loop of ``n`` iterations at least
    ``tasks`` parallel tasks."""
    per = max(1, int(n) // max(1, int(tasks)))
    return 1 << (per.bit_length() - 1)


def line_smoothing_factors(n: int, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Implicit residual smoothing along one grid line of ``n`` cells (Jameson & Baker, AIAA 83-1929):
    the Thomas factors ``(c', 1/den)`` of ``-eps x[j-1] + (1+2 eps) x[j] - eps x[j+1]`` (ends ``1+eps``)."""
    a = c = -eps
    b = np.full(n, 1.0 + 2.0 * eps)
    b[0] = b[-1] = 1.0 + eps
    cp = np.zeros(n)
    inv = np.zeros(n)
    prev = 0.0
    for k in range(n):  # n numbers, once per solver: not a loop over cells
        den = b[k] - a * prev
        inv[k] = 1.0 / den
        cp[k] = c * inv[k] if k < n - 1 else 0.0
        prev = cp[k]
    return cp, inv
