"""Convergence of a computed value with its resolution: observed order and Richardson extrapolation.

Used by the sweep's reports (the flutter speed against N) and by validation studies (a force against
the mesh level or the steps a cycle).
"""

from __future__ import annotations

import math


def difference_order(ns: list[int], vs: list[float], tol: float = 0.0) -> tuple[float | None, float | None]:
    """Observed order and Richardson-extrapolated value from three solutions at ``N_3 < N_2 < N_1``
    steps, with no reference value (Roache 1998; Celik et al., J. Fluids Eng. 130, 078001, 2008,
    eqns 3-6): with :math:`r_{21} = N_1/N_2`, :math:`r_{32} = N_2/N_3`,
    :math:`\\varepsilon_{21} = \\phi_2 - \\phi_1`, :math:`\\varepsilon_{32} = \\phi_3 - \\phi_2`, the order
    :math:`p` is the root of

    .. math::
        p \\ln r_{21} = \\ln (\\varepsilon_{32} / \\varepsilon_{21}) + \\ln \\frac{r_{21}^p - 1}{r_{32}^p - 1},
        \\qquad \\phi_{ext} = \\frac{r_{21}^p \\phi_1 - \\phi_2}{r_{21}^p - 1}

    (closed form :math:`p = \\ln(\\varepsilon_{32}/\\varepsilon_{21}) / \\ln r` for equal ratios; else
    bracketed in ``[1e-3, 30]`` by Brent's method: Celik's fixed-point iteration diverges where
    :math:`r_{32} > r_{21}^2`).  ``(None, None)`` where the convergence is not monotone (the differences
    change sign), no positive order fits (the differences do not shrink with N), a difference is not above
    ``tol`` relative to :math:`\\phi_1` (not resolved), or no order in the bracket fits."""
    if len(ns) != 3:
        return None, None
    (n3, v3), (n2, v2), (n1, v1) = sorted(zip(ns, vs))
    e21, e32 = v2 - v1, v3 - v2
    if abs(e21) <= tol * abs(v1) or abs(e32) <= tol * abs(v1) or (e21 > 0) != (e32 > 0):
        return None, None
    ratio = e32 / e21
    r21, r32 = n1 / n2, n2 / n3
    if math.isclose(r21, r32, rel_tol=1e-12):
        p = math.log(ratio) / math.log(r21)
        if not p > 0.0:  # the differences do not shrink as N grows
            return None, None
    else:
        from scipy.optimize import brentq

        def f(p):
            return p * math.log(r21) - math.log(ratio) - math.log((r21**p - 1.0) / (r32**p - 1.0))

        lo, hi = 1e-3, 30.0
        if f(lo) * f(hi) > 0:
            return None, None
        p = brentq(f, lo, hi, xtol=1e-12)
    return p, (r21**p * v1 - v2) / (r21**p - 1.0)
