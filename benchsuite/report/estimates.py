"""What the convergence rows say beyond themselves: converged estimates, this solver's own converged flutter
speed and its uncertainty, observed orders, the search's resolution, and the growth rate's slope in V*."""

from __future__ import annotations

import math

import numpy as np

from benchsuite.convergence import difference_order
from benchsuite.report.data import SweepData, ok_record
from benchsuite.report.rows import raw_convergence_rows
from benchsuite.sweep import Analysis, finest_roots, root_status


EXTRAPOLATION_ORDERS = (1.0, 8.0)  # observed orders whose extrapolation the own-converged value takes
CERTAINTY_WINDOW = 10.0            # estimates within this factor of the most certain one make the own value


def converged_estimates(rows: list[dict], xtol: float) -> dict[str, tuple[float, float, str]]:
    """Per scheme with two or more roots above its stability limit, an estimate of the converged flutter
    speed ``(value, uncertainty, kind)``:

    - ``"extrapolated"``: the Richardson extrapolation of its three finest roots (:func:`difference_order`)
      where the observed order is within ``EXTRAPOLATION_ORDERS`` (below first order the extrapolation
      lies far from the data); the uncertainty is its distance from the finest root, ``|V_ext - V_1|``;
    - ``"finest"``: else its root at the finest N; the uncertainty is the difference of its two finest
      roots, ``|V_1 - V_2|``: the error of ``V_1`` is below that wherever the sequence converges at least
      at first order with the N doubled (``|V_1 - V| ~ |V_1 - V_2| / (2^p - 1)``).  This is what lets
      a scheme whose roots have converged (differences below the solver's own noise, of no
      monotone sign, so with no order) count, and count most.

    Uncertainties are floored at :func:`resolution` of the search (relative)."""
    out: dict[str, tuple[float, float, str]] = {}
    orders = difference_orders(rows, resolution(xtol))
    for scheme, pts in _finest_points(rows).items():
        if len(pts) < 2:
            continue
        v1, v2 = pts[-1][1], pts[-2][1]
        floor = resolution(xtol) * abs(v1)
        p, ext = orders.get(scheme, (None, None))
        if ext is not None and EXTRAPOLATION_ORDERS[0] <= p <= EXTRAPOLATION_ORDERS[1]:
            out[scheme] = (ext, max(abs(ext - v1), floor), "extrapolated")
        else:
            out[scheme] = (v1, max(abs(v1 - v2), floor), "finest")
    return out


def self_converged(data: SweepData, rows: list[dict] | None = None) -> tuple[float | None, list[str], str]:
    """Where the reference is a case file's (another solver's number), this solver's own converged flutter
    speed ``(value, schemes, how)``.

    ``how = "estimates"``: the median of the schemes' :func:`converged_estimates` whose uncertainty is
    within ``CERTAINTY_WINDOW`` of the smallest (so a converged fourth-order scheme outweighs the
    extrapolations of second-order ones still 1e-4 away), at least two unless one is an extrapolation
    (a single finest root would make its own scheme's error there zero; with no second estimate there
    is no own value); ``"finest"``: where no scheme has two roots,
    the median of the roots at the finest N (at least two).  ``rows``: the convergence rows when the
    caller has them (they are not computed again)."""
    an = data.analysis
    if an.reference.get("kind") != "case":
        return None, [], ""
    rows = raw_convergence_rows(data) if rows is None else rows
    est = converged_estimates(rows, data.plan["search"]["xtol"])
    if est:
        best = min(u for _, u, _ in est.values())
        who = [s for s, (_, u, _) in est.items() if u <= CERTAINTY_WINDOW * best]
        if len(who) == 1 and est[who[0]][2] == "finest":
            # one scheme's own finest root would make its own error there read zero: take the next
            # most certain estimate with it, or none where there is no other
            if len(est) < 2:
                return None, [], ""
            who = sorted(est, key=lambda s: est[s][1])[:2]
        return float(np.median([est[s][0] for s in who])), who, "estimates"
    got = finest_roots(an)
    if len(got) < 2:
        return None, [], ""
    return float(np.median([v for _, v in got])), [s for s, _ in got], "finest"


def own_uncertainty(data: SweepData, rows: list[dict],
                    converged: tuple[float | None, list[str], str] | None = None) -> float | None:
    """The relative uncertainty of this solver's own converged flutter speed (:func:`self_converged`):
    the largest of the uncertainties of the estimates it is the median of, or, from finest roots alone,
    their spread (at least :func:`resolution`).  Errors against the own value below it are noise: the
    own value is known no better (on ``euler2d`` the pseudo-time tolerance sets it, about 1e-6, far above
    the search's 1e-8).  ``converged``: :func:`self_converged`'s answer where the caller has it."""
    own, who, how = self_converged(data, rows) if converged is None else converged
    if own is None:
        return None
    xtol = data.plan["search"]["xtol"]
    if how == "estimates":
        est = converged_estimates(rows, xtol)
        u = max(est[s][1] for s in who)
    else:
        vs = [v for s, v in finest_roots(data.analysis) if s in who]
        u = max(vs) - min(vs) if vs else 0.0
    return max(u / abs(own), resolution(xtol))


def resolution(xtol: float) -> float:
    """Errors below this are not resolved: the roots agree with a Brent search to 1e-13 within about 1e-9
    at ``xtol = 1e-8`` (the search's last secant step is below ``xtol``, its error far below)."""
    return 0.2 * xtol


#: An error is "well above" the resolution, for an order fit, beyond this multiple of it.
ORDER_RESOLUTION_FACTOR = 10.0
#: The two local orders of a three-point fit agree within this fraction where the range is asymptotic.
ASYMPTOTIC_SPREAD = 0.25


def _order_points(rows: list[dict], scheme: str, xtol: float) -> list[tuple[int, float]]:
    """The three finest N (or fewer) whose errors are of one sign, well above the resolution
    (``ORDER_RESOLUTION_FACTOR`` times it), shrinking as N grows and not below the limit."""
    floor = ORDER_RESOLUTION_FACTOR * resolution(xtol)
    pts = sorted((r["n_per_period"], r["relative_error"]) for r in rows if r["scheme"] == scheme
                 and r["relative_error"] is not None and abs(r["relative_error"]) > floor
                 and not r["below_stability_limit"])
    run: list[tuple[int, float]] = []
    for n, e in reversed(pts):                      # finest first
        if run and ((e > 0) != (run[0][1] > 0) or abs(e) <= abs(run[-1][1])):
            break                                   # a sign change, or an error that does not shrink with N
        run.append((n, e))
    return run[:3]


def observed_orders(rows: list[dict], xtol: float) -> dict[str, float | None]:
    """Slope of ``log |error|`` against ``log(1/N)`` per scheme, at the fine end of the N list.

    The fit takes the three finest N whose errors are of one sign, shrink with N and lie well above
    :func:`resolution` (ten times it; none below the scheme's accuracy limit): an error that changes
    sign, or stops shrinking, is not in its asymptotic range there.  ``None`` where there are not three
    such N; :func:`orders_asymptotic` says whether the fit's two local orders agree."""
    out: dict[str, float | None] = {}
    for scheme in dict.fromkeys(r["scheme"] for r in rows):
        run = _order_points(rows, scheme, xtol)
        if len(run) >= 3:
            n, e = np.array([(a, abs(b)) for a, b in run], float).T
            out[scheme] = float(-np.polyfit(np.log(n), np.log(e), 1)[0])
        else:
            out[scheme] = None
    return out


def orders_asymptotic(rows: list[dict], xtol: float, declared: dict[str, int] | None = None) -> dict[str, bool | None]:
    """Per scheme, whether its observed order comes from the asymptotic range: the local orders
    ``log(e_i / e_i+1) / log(N_i+1 / N_i)`` of the fit's two intervals agree within
    ``ASYMPTOTIC_SPREAD`` of their size, and (where the scheme's ``declared`` order is given) the fit
    is not more than half an order above it (a leading error term that cancels over the fitted N shows
    a higher order before the declared one takes over: IALM4 on typical-section, 5.05 from N = 40-100,
    its error changing sign near N = 1800).  ``None`` where no order is fitted."""
    out: dict[str, bool | None] = {}
    for scheme in dict.fromkeys(r["scheme"] for r in rows):
        run = sorted(_order_points(rows, scheme, xtol))
        if len(run) < 3:
            out[scheme] = None
            continue
        (n1, e1), (n2, e2), (n3, e3) = [(a, abs(b)) for a, b in run]
        p1, p2 = math.log(e1 / e2) / math.log(n2 / n1), math.log(e2 / e3) / math.log(n3 / n2)
        fit = math.log(e1 / e3) / math.log(n3 / n1)
        above = declared is not None and scheme in declared and fit > declared[scheme] + 0.5
        out[scheme] = abs(p1 - p2) <= ASYMPTOTIC_SPREAD * max(abs(p1), abs(p2)) and not above
    return out


def order_text(order: float | None, asymptotic: bool | None) -> str:
    """An observed order as the tables print it: ``—``, ``4.00``, or ``5.3 (pre-asymptotic)``."""
    if order is None or not math.isfinite(order):
        return "—"
    return f"{order:.2f}" if asymptotic is not False else f"{order:.2g} (pre-asymptotic)"


def difference_orders(rows: list[dict], tol: float) -> dict[str, tuple[float | None, float | None]]:
    """Per scheme, :func:`difference_order` of the flutter speed over its three finest N with a root
    (none below the scheme's stability limit)."""
    out = {}
    for scheme, pts in _finest_points(rows).items():
        pts = pts[-3:]
        out[scheme] = difference_order([n for n, _ in pts], [v for _, v in pts], tol) if len(pts) == 3 else (None, None)
    return out


def _finest_points(rows: list[dict]) -> dict[str, list[tuple[int, float]]]:
    """Per scheme, its ``(N, V*_f)`` with a root, none below the scheme's stability limit, by N."""
    return {scheme: sorted((r["n_per_period"], r["flutter_speed_index"]) for r in rows if r["scheme"] == scheme
                           and r["flutter_speed_index"] is not None and not r["below_stability_limit"])
            for scheme in dict.fromkeys(r["scheme"] for r in rows)}


def growth_slope(an: Analysis) -> float | None:
    """``d sigma / d V*`` at the flutter point: median over schemes of the secant through the two runs of the
    finest-N flutter search nearest its root."""
    ns = an.plan["n_per_period"]
    slopes = []
    for s in an.plan["schemes"]:
        rec = ok_record(an.flutter.get((s, ns[-1]), (None, None))[1])
        if rec is None or root_status(rec.result, an.omega_ref) != "ok":
            continue
        root = rec.result["flutter_speed_index"]
        runs = sorted((x for x in rec.result["runs"] if x["status"] == "ok"), key=lambda x: abs(x["vstar"] - root))
        if len(runs) >= 2 and runs[0]["vstar"] != runs[1]["vstar"]:
            slopes.append((runs[0]["search_growth_rate"] - runs[1]["search_growth_rate"]) / (runs[0]["vstar"] - runs[1]["vstar"]))
    return float(np.median(slopes)) if slopes else None
