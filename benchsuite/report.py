"""Tables and figures of a sweep, from stored results only (nothing is recomputed).

``benchsuite report --case C --solver S`` reads the latest sweep's plan (``results/C/S/sweep.json``),
replays the sweep's :class:`~benchsuite.sweep.Planner` against the store, and writes under
``reports/C/S/``:

- ``report.md``: the header (command, date, git commit, machine), the criterion, the tables;
- ``convergence.csv``: flutter speed index and its error per scheme and N (the paper's Table 1), and, where
  the reference is a case file's, the error against the solver's own converged value;
- ``stability.csv`` and ``stability_runs.csv``: each scheme's stability limit, and every run of the scan;
- ``cost.csv``: wall time of 20 flutter periods, fluid solves a step, time per fluid solve (Table 2);
- ``responses.png`` (Figs. 3-6), ``unstable.png`` (Fig. 7), ``accuracy_cost.png``, ``convergence.png``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchsuite.api import BenchsuiteError
from benchsuite.convergence import difference_order  # noqa: F401 - re-exported
from benchsuite.store import CorruptResult, Record, ResultsStore, atomic_write_bytes, atomic_write_text, git_commit, machine_info
from benchsuite.sweep import PARASITIC_BAND, Analysis, Planner, finest_roots, is_failed, root_status, unit_label

REPORT_PERIODS = 20.0   # the paper's Table 2 times 20 flutter periods


@dataclass
class SweepData:
    """A sweep's analysis and where its records came from."""

    analysis: Analysis
    corrupt: list = field(default_factory=list)
    missing: list = field(default_factory=list)

    @property
    def plan(self) -> dict:
        return self.analysis.plan


def collect(analysis: Analysis, corrupt: list | None = None) -> SweepData:
    data = SweepData(analysis, list(corrupt or []))
    data.missing = [unit_label(c) for c in analysis.needed]
    return data


def load(results: str | Path, case: str, solver: str, registry=None) -> SweepData:
    """The latest sweep of ``case`` with ``solver`` stored under ``results``; replayed, never recomputed."""
    store = ResultsStore(results)
    try:
        manifest = store.load_manifest(case, solver)
    except CorruptResult as exc:
        raise BenchsuiteError(str(exc)) from None
    if manifest is None:
        raise BenchsuiteError(f"no sweep of case {case!r} with solver {solver!r} under {store.root}/: "
                              f"run `benchsuite sweep --case {case} --solver {solver}` first")
    planner = Planner(manifest["plan"], registry)
    corrupt: list[str] = []

    def lookup(cfg: dict) -> Any:
        try:
            return store.load(cfg)
        except CorruptResult as exc:
            corrupt.append(str(exc))
            return None

    return collect(planner.analyse(lookup), corrupt)


# =================================================================================================
# tables
# =================================================================================================
def _records(rec: Any) -> Record | None:
    return rec if isinstance(rec, Record) and not is_failed(rec) else None


def stability_limits(data: SweepData) -> dict[str, int | None]:
    return {s: ss.scan.limit for s, ss in data.analysis.stability.items() if ss.status == "done"}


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
    rows = _convergence_rows(data) if rows is None else rows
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


def convergence_rows(data: SweepData) -> list[dict]:
    """One row per scheme and N: status, flutter speed index, frequency, error against the reference
    (and against this solver's own converged value, :func:`self_converged`, where there is one)."""
    return _rows_and_own(data)[0]


def _rows_and_own(data: SweepData) -> tuple[list[dict], tuple[float | None, list[str], str]]:
    """:func:`convergence_rows` and the :func:`self_converged` value they were measured against."""
    rows = _convergence_rows(data)
    converged = self_converged(data, rows)
    own = converged[0]
    if own:
        for row in rows:
            if row["flutter_speed_index"] is not None:
                row["error_vs_converged"] = row["flutter_speed_index"] / own - 1.0
    return rows, converged


def _convergence_rows(data: SweepData) -> list[dict]:
    an = data.analysis
    ref = an.reference.get("vstar")
    limits = stability_limits(data)
    rows = []
    for (scheme, n), (cfg, rec) in an.flutter.items():
        row: dict[str, Any] = {"scheme": scheme, "n_per_period": n, "status": "missing", "flutter_speed_index": None,
                               "flutter_frequency": None, "relative_error": None, "reference_flutter_speed_index": ref,
                               "raw_root": None, "below_stability_limit": None, "search_runs": None,
                               "search_wall_time_s": None, "search_cpu_time_s": None, "error": ""}
        if is_failed(rec):
            row["status"] = "failed"
            row["error"] = rec.result.get("error", "") if isinstance(rec, Record) else ""
        elif isinstance(rec, Record):
            res = rec.result
            status = root_status(res, an.omega_ref)
            row.update(status=status, raw_root=res.get("flutter_speed_index"), search_runs=res.get("n_runs"),
                       search_wall_time_s=sum(r["wall_time_s"] for r in res["runs"]),
                       search_cpu_time_s=sum(r.get("cpu_time_s") or 0.0 for r in res["runs"]))
            if status == "ok":
                row["flutter_speed_index"] = res["flutter_speed_index"]
                row["flutter_frequency"] = res["flutter_frequency"]
                if ref:
                    row["relative_error"] = res["flutter_speed_index"] / ref - 1.0
        if scheme in limits:
            lim = limits[scheme]
            row["below_stability_limit"] = bool(lim is None or n < lim)
        rows.append(row)
    return rows


def resolution(xtol: float) -> float:
    """Errors below this are not resolved: the roots agree with a Brent search to 1e-13 within about 1e-9
    at ``xtol = 1e-8`` (the search's last secant step is below ``xtol``, its error far below)."""
    return 0.2 * xtol


def observed_orders(rows: list[dict], xtol: float) -> dict[str, float | None]:
    """Slope of ``log |error|`` against ``log(1/N)`` per scheme, at the fine end of the N list.

    The fit takes the three finest N whose errors are resolved (above :func:`resolution`; none below
    the scheme's stability limit) and of one sign: an error that changes sign between two N is not in
    its asymptotic range there.  ``None`` where there are not three such N.
    """
    out: dict[str, float | None] = {}
    for scheme in dict.fromkeys(r["scheme"] for r in rows):
        pts = sorted((r["n_per_period"], r["relative_error"]) for r in rows if r["scheme"] == scheme
                     and r["relative_error"] is not None and abs(r["relative_error"]) > resolution(xtol)
                     and not r["below_stability_limit"])
        run: list[tuple[int, float]] = []
        for n, e in reversed(pts):
            if run and (e > 0) != (run[0][1] > 0):
                break
            run.append((n, e))
        run = run[:3]
        if len(run) >= 3:
            n, e = np.array([(a, abs(b)) for a, b in run], float).T
            out[scheme] = float(-np.polyfit(np.log(n), np.log(e), 1)[0])
        else:
            out[scheme] = None
    return out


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


def stability_rows(data: SweepData) -> list[dict]:
    an = data.analysis
    rows = []
    conds = [c[0] for c in an.conditions]
    for scheme, ss in an.stability.items():
        row: dict[str, Any] = {"scheme": scheme, "status": ss.status, "stability_limit": ss.scan.limit,
                               "n_min": ss.scan.grid[0], "n_max": ss.scan.grid[-1], "n_below": ss.scan.below,
                               "failure_below": "", "runs": sum(len(e) for _, e, _ in ss.trail)}
        for label in conds:
            sc, wc = ss.conv.get(label, (None, None))
            row[f"converged_growth_rate[{label}]"] = sc
            row[f"converged_frequency[{label}]"] = wc
        by_n = {n: (entries, passed) for n, entries, passed in ss.trail}
        if ss.scan.limit in by_n:
            for label, v, cfg, rec, passed, why in by_n[ss.scan.limit][0]:
                r = _records(rec)
                row[f"growth_rate_at_limit[{label}]"] = r.result.get("growth_rate") if r else None
        if ss.scan.below in by_n:
            why = [f"{label}: {w}" for label, v, cfg, rec, passed, w in by_n[ss.scan.below][0] if passed is False]
            row["failure_below"] = "; ".join(why)
        if ss.status == "failed":
            errs = {e[3].result.get("error", "") for _, entries, _ in ss.trail for e in entries
                    if isinstance(e[3], Record) and is_failed(e[3])}
            row["failure_below"] = "run failed: " + "; ".join(sorted(errs))
        rows.append(row)
    return rows


def stability_run_rows(data: SweepData) -> list[dict]:
    rows = []
    for scheme, ss in data.analysis.stability.items():
        for n, entries, passed in ss.trail:
            for label, v, cfg, rec, p, why in entries:
                r = _records(rec)
                rows.append({"scheme": scheme, "n_per_period": n, "condition": label, "vstar": v,
                             "status": (r.result["status"] if r else ("failed" if is_failed(rec) else "missing")),
                             "growth_rate": r.result.get("growth_rate") if r else None,
                             "frequency": r.result.get("frequency") if r else None,
                             "passed": p, "why": why, "n_passed": passed,
                             "wall_time_s": r.result.get("wall_time_s") if r else None})
    return rows


def cost_rows(data: SweepData) -> list[dict]:
    """Per scheme and N: wall and CPU time of 20 flutter periods, fluid solves a step, time per fluid solve.

    Times are medians over the flutter search's runs that did not diverge, per step, times ``20 N``
    steps; time per fluid solve is the coupled wall time of a run over its fluid solves, and the flow
    solver's own share (``fluid_time_per_solve_us``).
    """
    rows = []
    for (scheme, n), (cfg, rec) in data.analysis.flutter.items():
        r = _records(rec)
        row: dict[str, Any] = {"scheme": scheme, "n_per_period": n, "family": None, "fluid_solves_per_step": None,
                               "wall_time_20_periods_s": None, "cpu_time_20_periods_s": None,
                               "time_per_fluid_solve_us": None, "fluid_time_per_solve_us": None,
                               "measured_fluid_solves_per_step": None, "runs_timed": 0}
        if r is not None:
            info = r.result.get("scheme_info", {})
            row["family"] = info.get("family")
            row["fluid_solves_per_step"] = info.get("fluid_solves_per_step")
            ok = [x for x in r.result["runs"] if x["status"] == "ok" and x["steps"] > 0 and x["fluid_solves"] > 0]
            if ok:
                steps = REPORT_PERIODS * n
                row["wall_time_20_periods_s"] = float(np.median([x["wall_time_s"] / x["steps"] for x in ok])) * steps
                row["cpu_time_20_periods_s"] = float(np.median([(x.get("cpu_time_s") or 0.0) / x["steps"] for x in ok])) * steps
                row["time_per_fluid_solve_us"] = float(np.median([x["wall_time_s"] / x["fluid_solves"] for x in ok])) * 1e6
                row["fluid_time_per_solve_us"] = float(np.median([x["fluid_wall_time_s"] / x["fluid_solves"] for x in ok])) * 1e6
                row["measured_fluid_solves_per_step"] = float(np.median(
                    [(x["fluid_solves"] - x.get("startup_fluid_solves", 0)) / x["steps"] for x in ok]))
                row["runs_timed"] = len(ok)
        rows.append(row)
    return rows


def tables(data: SweepData) -> dict:
    conv, converged = _rows_and_own(data)
    xtol = data.plan["search"]["xtol"]
    return {"convergence": conv, "self_converged": converged, "own_uncertainty": own_uncertainty(data, conv, converged),
            "orders": observed_orders(conv, xtol),
            "difference_orders": difference_orders(conv, resolution(xtol)),
            "stability": stability_rows(data), "stability_runs": stability_run_rows(data), "cost": cost_rows(data)}


# =================================================================================================
# formatting
# =================================================================================================
def _fmt(x: Any, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return format(x, spec)


def convergence_cell(row: dict) -> str:
    if row["status"] != "ok":
        return row["status"]
    return f"{row['flutter_speed_index']:#.6g}" + ("†" if row["below_stability_limit"] else "")


def error_cell(row: dict, key: str = "relative_error") -> str:
    if row["status"] != "ok" or row.get(key) is None:
        return row["status"] if row["status"] != "ok" else "—"
    return f"{row[key]:+.1e}"


def published_limits(plan: dict) -> tuple[dict, list[str], list[str]]:
    """The case file's ``[published.stability_limits]``: ``(scheme -> text, extra column, note lines)``."""
    pub = plan.get("published") or {}
    limits = pub.get("stability_limits") or {}
    if not limits:
        return {}, [], []
    return (dict(limits), ["published"],
            [f"`published`: the smallest stable N as {pub.get('source', 'the case file')} states it (quoted from "
             f"the case file's `[published]` table; a different flow solver and mesh, so a comparison of trends, "
             f"not a check of digits).", ""])


def limit_text(row: dict) -> str:
    if row["status"] != "done":
        return row["status"]
    if row["stability_limit"] is None:
        return f"> {row['n_max']}"
    if row["n_below"] is None:
        return f"≤ {row['stability_limit']}"
    return str(row["stability_limit"])


def _wide(rows: list[dict], schemes: list[str], ns: list[int], cell) -> list[list[str]]:
    by = {(r["scheme"], r["n_per_period"]): r for r in rows}
    return [[s] + [cell(by[(s, n)]) if (s, n) in by else "" for n in ns] for s in schemes]


def markdown_table(header: list[str], body: list[list[str]]) -> str:
    def esc(x: Any) -> str:
        return str(x).replace("|", "\\|")

    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def growth_slope(an: Analysis) -> float | None:
    """``d sigma / d V*`` at the flutter point: median over schemes of the secant through the two runs of the
    finest-N flutter search nearest its root."""
    ns = an.plan["n_per_period"]
    slopes = []
    for s in an.plan["schemes"]:
        rec = _records(an.flutter.get((s, ns[-1]), (None, None))[1])
        if rec is None or root_status(rec.result, an.omega_ref) != "ok":
            continue
        root = rec.result["flutter_speed_index"]
        runs = sorted((x for x in rec.result["runs"] if x["status"] == "ok"), key=lambda x: abs(x["vstar"] - root))
        if len(runs) >= 2 and runs[0]["vstar"] != runs[1]["vstar"]:
            slopes.append((runs[0]["search_growth_rate"] - runs[1]["search_growth_rate"]) / (runs[0]["vstar"] - runs[1]["vstar"]))
    return float(np.median(slopes)) if slopes else None


def _speed_equivalent(plan: dict, an: Analysis) -> str:
    st = plan["stability"]
    slope, vref = growth_slope(an), an.reference.get("vstar")
    conds = an.conditions
    convs = [ss.conv.get(conds[0][0]) for ss in an.stability.values() if conds and ss.conv.get(conds[0][0])]
    if not (slope and vref and convs and slope > 0):
        return ""
    s = abs(convs[0][0])
    return (f"Near V_f the growth rate rises by dσ/dV\\* ≈ {slope:.3g} (from the finest-N flutter searches), so the "
            f"growing-side tolerance at V_f, {st['tolerance'] * s:.3g}, is a flutter speed about "
            f"{100 * st['tolerance'] * s / (slope * vref):.2g} % below V_f. ")


def criterion_text(plan: dict, an: Analysis) -> str:
    st = plan["stability"]
    ref = an.reference
    conv_src = {"exact": "exact, the least-damped oscillatory eigenvalue of the flow solver's coupled linear system "
                         "(`monolithic_matrix`)",
                "finest": (f"the median identified growth rate and frequency of the runs at N = {plan['n_per_period'][-1]} "
                           f"that stay bounded and turn at {PARASITIC_BAND[0]:g}–{PARASITIC_BAND[1]:g} × ω_f, over the schemes "
                           + "; ".join(f"{label}: {', '.join(names) or 'none'}" for label, names in an.conv_schemes.items()))
                }.get(an.conv_source, "—")
    return (
        f"A scheme is stable at N when its runs at **V\\* = {st['fraction']:g} V_f** (sub-critical) and at **V\\* = V_f** "
        f"(the flutter point), each {st['periods']:g} flutter periods long from the case's perturbation, both "
        f"(1) stay bounded (no divergence: max|E| < {plan['divergence_factor']:g} × its initial value) and "
        f"(2) agree in growth rate with the converged response: the identified (matrix-pencil) growth rate σ "
        f"lies within σ_c − {st['damping_tolerance']:g} s ≤ σ ≤ σ_c + {st['tolerance']:g} s, s = |σ_c({st['fraction']:g} V_f)| "
        f"(growth beyond the converged response is instability; extra numerical damping is an error of accuracy, "
        f"tolerated up to {1 + st['damping_tolerance']:g} × the converged damping). "
        f"V_f = {_fmt(ref.get('vstar'), '.6g')} ({ref.get('source', '—')}); σ_c: {conv_src}. "
        + _speed_equivalent(plan, an) +
        f"The limit is the smallest N that passes: N is scanned up a ×{st['grid_ratio']:g} grid from the scheme's "
        f"minimum (at least 4) to the finest N of the sweep, a pass counts once the next grid point passes too, "
        f"and the limit is bisected between the last failing N and that grid point (this assumes that stability, "
        f"once reached, persists at larger N; that is checked at the grid points only)."
    )


# =================================================================================================
# writing
# =================================================================================================
def _csv(path: Path, rows: list[dict]) -> Path:
    import pandas as pd

    atomic_write_text(path, pd.DataFrame(rows).to_csv(index=False))
    return path


def _header(data: SweepData, command: str) -> list[str]:
    plan = data.plan
    mi = machine_info()
    metas = []
    for (cfg, rec) in data.analysis.flutter.values():
        if isinstance(rec, Record):
            metas.append(rec.meta)
    for ss in data.analysis.stability.values():
        for _, entries, _ in ss.trail:
            metas += [e[3].meta for e in entries if isinstance(e[3], Record)]
    commits = sorted({m.get("commit", "unknown") for m in metas})
    versions = sorted({m.get("version", "unknown") for m in metas})
    hosts = sorted({f"{m.get('hostname', '?')} ({m.get('cores', '?')} cores, {m.get('cpu_model', '?')})" for m in metas})
    return [
        f"# Sweep report: `{plan['case']['name']}` with flow solver `{plan['solver']['name']}`",
        "",
        f"- Produced by: `{command}`",
        f"- Date: {time.strftime('%Y-%m-%d %H:%M:%S %Z')}",
        f"- Git commit: `{git_commit()}`",
        f"- Machine: {mi['hostname']}, {mi['cores']} cores, {mi['cpu_model']} (Python {mi['python']}, numpy {mi['numpy']})",
        f"- Results: {len(metas)} stored units, computed by benchsuite {', '.join(versions) or '—'} at commit(s) "
        f"{', '.join(f'`{c}`' for c in commits) or '—'} on {'; '.join(hosts) or '—'}",
        f"- Plan: schemes {', '.join(plan['schemes'])}; N = {', '.join(map(str, plan['n_per_period']))}; "
        + _plan_runs(data) + f"solver settings {plan['solver']['settings']}; "
        f"dt = T_f / N with ω_f = {data.analysis.omega_ref:.6g}",
        "",
    ]


def _plan_runs(data: SweepData) -> str:
    """What the header says of the runs: the flutter searches' and the stability runs' lengths (where planned)."""
    plan = data.plan
    searches = any(t in plan["tables"] for t in ("convergence", "cost")) or not data.analysis.reference
    out = ""
    if searches:
        out += (f"flutter searches of {plan['periods']:g}-period runs from V\\* = {data.analysis.vstar0:.6g} "
                f"(relative first step {plan['search']['step']:g}, tolerance {plan['search']['xtol']:g}); ")
    if "stability" in plan["tables"]:
        out += f"stability runs of {plan['stability']['periods']:g} periods; "
    return out


def write_reports(data: SweepData, reports_root: str | Path, command: str | None = None) -> list[Path]:
    """Write ``report.md``, the CSV tables and the figures under ``reports_root/<case>/<solver>/``."""
    plan = data.plan
    out = Path(reports_root) / plan["case"]["name"] / plan["solver"]["name"]
    out.mkdir(parents=True, exist_ok=True)
    command = command or "benchsuite report"
    t = tables(data)
    an = data.analysis
    files: list[Path] = []
    md = _header(data, command)
    if data.missing or data.corrupt:
        md += ["> **Incomplete:** " + f"{len(data.missing)} units missing, {len(data.corrupt)} corrupt "
               "(rerun `benchsuite sweep` with the same options to complete).", ""]
    schemes, ns = plan["schemes"], plan["n_per_period"]
    if "convergence" in plan["tables"]:
        ref = an.reference
        md += ["## Convergence of the flutter speed index (the paper's Table 1)", "",
               f"Flutter speed index V\\*_f per scheme and N (steps per flutter period). `unstable`: the response grows at "
               f"every V\\* down to {plan['search']['vmin_factor']:g} × the start, or the only root found is that of a "
               f"parasitic mode (its frequency outside {PARASITIC_BAND[0]:g}–{PARASITIC_BAND[1]:g} × ω_f); † : N below the "
               f"scheme's stability limit (see below).", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns], _wide(t["convergence"], schemes, ns, convergence_cell)),
               "",
               f"Relative error against V\\*_f = {_fmt(ref.get('vstar'), '.8g')} ({ref.get('source', '—')}), "
               f"and the observed order (slope of log|error| against log N over the three finest N whose "
               f"errors are of one sign and above {resolution(plan['search']['xtol']):g}, where the roots are resolved):", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns] + ["order"],
                              [r + [_fmt(t["orders"].get(r[0]), ".2f")] for r in
                               _wide(t["convergence"], schemes, ns, error_cell)]),
               ""]
        own, who, how = t["self_converged"]
        if own is not None:
            if how == "estimates":
                est = converged_estimates(t["convergence"], plan["search"]["xtol"])
                what = {"extrapolated": "extrapolated", "finest": "finest root"}
                basis = (f"the median of the most certain estimates, {', '.join(f'{s} ({what[est[s][2]]} {est[s][0]:.6g} ± {est[s][1]:.1e})' for s in who)}. "
                         f"A scheme's estimate is its Richardson extrapolation from its three finest N where the observed "
                         f"order is {EXTRAPOLATION_ORDERS[0]:g}-{EXTRAPOLATION_ORDERS[1]:g}, uncertain by its distance "
                         f"from the finest root; else its finest root, uncertain by the difference of its two finest "
                         f"roots; the estimates within {CERTAINTY_WINDOW:g} × the smallest uncertainty count")
            else:
                basis = f"the median of the roots at N = {ns[-1]} of {', '.join(who)}"
            md += [f"The reference above is the case file's, another solver's number, so those errors mix this "
                   f"solver's own discretisation error with the coupling's. The time-step error of the coupling, "
                   f"as far as N = {ns[-1]} converges it: relative error against this solver's own V\\*_f = {own:.6g} "
                   f"({basis}):", "",
                   markdown_table(["scheme"] + [f"N={n}" for n in ns] + ["order", "extrapolated V\\*_f"],
                                  [r + [_fmt(t["difference_orders"].get(r[0], (None, None))[0], ".2f"),
                                        _fmt(t["difference_orders"].get(r[0], (None, None))[1], ".6g")]
                                   for r in _wide(t["convergence"], schemes, ns,
                                                  lambda r: error_cell(r, "error_vs_converged"))]),
                   "",
                   "`order`, `extrapolated`: the observed order and the Richardson-extrapolated flutter speed from the "
                   "differences of the scheme's own roots at its three finest N (no reference needed; Celik et al., "
                   "J. Fluids Eng. 130, 2008); `—` where there are not three roots above the stability limit or they "
                   "do not converge monotonically. The coupled error includes the flow solver's own time "
                   "discretisation, which dt = T_f / N refines with the coupling: the observed order is the lower "
                   f"of the two. Errors below {t['own_uncertainty']:.1e}, the own value's uncertainty ("
                   + ("the largest of its estimates'" if how == "estimates" else "the spread of the roots it is the median of")
                   + "), are within its noise: they say the scheme has converged, not by how much "
                   "(the convergence figure draws that line).", ""]
        files.append(_csv(out / "convergence.csv", t["convergence"]))
    if "stability" in plan["tables"]:
        pub, pub_cols, pub_note = published_limits(plan)
        md += ["## Stability limits", "", criterion_text(plan, an), "", *pub_note,
               markdown_table(["scheme", "smallest stable N", "just below", "why it fails just below", *pub_cols],
                              [[r["scheme"], limit_text(r), _fmt(r["n_below"], "d"), r["failure_below"] or "—",
                                *([pub.get(r["scheme"], "—")] if pub_cols else [])]
                               for r in t["stability"]]), "",
               "Responses at the N just below each limit, at the condition that fails there (red), beside the run at "
               "the limit (grey), the paper's Fig. 7. Every stability run and its verdict is in stability_runs.csv.", "",
               "![unstable responses just below the limit](unstable.png)", "",
               "The same runs as envelopes on a log scale, where a slope is a growth rate (dashed: the converged one):",
               "", "![their envelopes](unstable_envelope.png)", ""]
        files.append(_csv(out / "stability.csv", t["stability"]))
        files.append(_csv(out / "stability_runs.csv", t["stability_runs"]))
    if "cost" in plan["tables"]:
        by = {(r["scheme"], r["n_per_period"]): r for r in t["cost"]}
        body = []
        for s in schemes:
            first = next((by[(s, n)] for n in ns if (s, n) in by and by[(s, n)]["family"] is not None), None)
            per_solve = [by[(s, n)]["time_per_fluid_solve_us"] for n in ns if (s, n) in by
                         and by[(s, n)]["time_per_fluid_solve_us"] is not None]
            fluid = [by[(s, n)]["fluid_time_per_solve_us"] for n in ns if (s, n) in by
                     and by[(s, n)]["fluid_time_per_solve_us"] is not None]
            body.append([s, (first or {}).get("family") or "—", _fmt((first or {}).get("fluid_solves_per_step"), "")]
                        + [_fmt(by[(s, n)]["wall_time_20_periods_s"], ".3g") if (s, n) in by else "" for n in ns]
                        + [_fmt(float(np.median(per_solve)) if per_solve else None, ".3g"),
                           _fmt(float(np.median(fluid)) if fluid else None, ".3g")])
        groups: dict[Any, list[dict]] = {}
        for r in t["cost"]:
            if r["fluid_solves_per_step"] is not None:
                groups.setdefault(r["fluid_solves_per_step"], []).append(r)
        gbody = []
        for k in sorted(groups, key=str):
            members = sorted({r["scheme"] for r in groups[k]})
            cells = []
            for n in ns:
                vals = [r["wall_time_20_periods_s"] for r in groups[k] if r["n_per_period"] == n and r["wall_time_20_periods_s"]]
                cells.append(_fmt(float(np.mean(vals)) if vals else None, ".3g"))
            gbody.append([f"{k} ({', '.join(members)})"] + cells)
        cpu_body = [[s] + [_fmt(by[(s, n)]["cpu_time_20_periods_s"], ".3g") if (s, n) in by else "" for n in ns]
                    for s in schemes]
        md += ["## Cost (the paper's Table 2)", "",
               f"Wall time of {REPORT_PERIODS:g} flutter periods in seconds (median time a step over the flutter search's "
               f"runs that stayed bounded, times {REPORT_PERIODS:g} N), fluid solves a step, and time per fluid solve: "
               "the coupled step's wall time over its fluid solves, and the flow solver's own share. Runs ran one per "
               "worker process, single-threaded; wall times on a shared machine are noisy (CPU times are in cost.csv).", "",
               markdown_table(["scheme", "family", "fluid solves/step"] + [f"N={n}" for n in ns]
                              + ["µs per fluid solve", "flow's µs per solve"], body), "",
               "Grouped by fluid solves a step, as in the paper (mean over the group's schemes):", "",
               markdown_table(["fluid solves/step"] + [f"N={n}" for n in ns], gbody), "",
               f"CPU time of {REPORT_PERIODS:g} flutter periods in seconds (the worker's own CPU time, which other "
               "load on the machine does not inflate as it does wall time):", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns], cpu_body), "",
               "![accuracy against cost](accuracy_cost.png)", ""]
        files.append(_csv(out / "cost.csv", t["cost"]))
    if "convergence" in plan["tables"]:
        md += ["## Figures", "", "![error against N](convergence.png)", "",
               f"Pitch response at V\\* = {an.vstar0:.6g} (where every flutter search starts), several N per scheme "
               "(the paper's Figs. 3-6):", "", "![responses](responses.png)", ""]
    figs = _figures(data, t, out)
    files += figs
    report = out / "report.md"
    atomic_write_text(report, "\n".join(md) + "\n")
    return [report] + files


# =================================================================================================
# figures
# =================================================================================================
def _pitch_index(dof_names: list[str]) -> int:
    for i, name in enumerate(dof_names):
        if name.lower() in ("alpha", "pitch", "theta"):
            return i
    return len(dof_names) - 1 if dof_names else 0


def _savefig(fig, path: Path) -> Path:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())
    return path


def _figure_error(t: dict) -> tuple[str, str]:
    """Which error the figures plot: against the solver's own converged value where the tables have it."""
    if any(r.get("error_vs_converged") is not None for r in t["convergence"]):
        return "error_vs_converged", "V*_f(own, converged)"
    return "relative_error", "V*_ref"


def _series_style(k: int) -> dict:
    """Line style of the ``k``-th scheme: the ten default colours, then again with another marker and
    dash (fourteen schemes would otherwise share colours: ca-rk and ia-rk both blue)."""
    return dict(color=f"C{k % 10}", marker="osD^v"[(k // 10) % 5], ls=("-", "--", "-.", ":")[(k // 10) % 4])


def _loglog_errors(plt, series: dict[str, list[tuple[float, float]]], xtol: float, xlabel: str, ylabel: str,
                   title: str, path: Path, noise: float | None = None) -> Path:
    """One log-log figure of flutter-speed errors, a line per scheme, with the root tolerance and, where
    the errors are against the solver's own converged value, that value's uncertainty (``noise``)."""
    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    for k, (s, pts) in enumerate(series.items()):
        if pts:
            x, y = zip(*pts)
            ax.loglog(x, y, **_series_style(k), ms=4, label=s)
    ax.axhline(xtol, color="0.5", ls=":", lw=0.8, label="root tolerance")
    if noise is not None:
        ax.axhline(noise, color="0.3", ls="--", lw=0.8, label="own value's uncertainty")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)  # beside, not over, the lines
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    saved = _savefig(fig, path)
    plt.close(fig)
    return saved


def _grid(n: int):
    import matplotlib.pyplot as plt

    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.2 * cols, 2.3 * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.axis("off")
    return fig, flat[:n]


def _pick_ns(ns: list[int], k: int = 4) -> list[int]:
    if len(ns) <= k:
        return list(ns)
    return sorted({ns[0], ns[1], ns[len(ns) // 2], ns[-1]})


def _envelope(t: np.ndarray, y: np.ndarray, samples_per_period: float) -> tuple[np.ndarray, np.ndarray]:
    """Max of ``|y|`` over consecutive half periods, at the windows' centres."""
    w = max(2, int(math.ceil(samples_per_period / 2)))
    n = len(y) // w
    if n == 0:
        return t[:1], np.abs(y[:1])
    yy = np.abs(y[: n * w]).reshape(n, w).max(axis=1)
    tt = t[: n * w].reshape(n, w).mean(axis=1)
    return tt, yy


def _stability_panel(ax, s: str, ss, period: float, envelope: bool) -> None:
    ax.grid(alpha=0.3)
    by_n = {n: entries for n, entries, _ in ss.trail}
    entries = by_n.get(ss.scan.below) if ss.scan.below is not None else None
    if not entries:
        msg = f"stable at every N tried (from N = {ss.scan.grid[0]})" if ss.status == "done" else f"no limit: {ss.status}"
        ax.set_title(s, fontsize=10)
        ax.text(0.5, 0.5, msg, ha="center", va="center", transform=ax.transAxes, fontsize=9)
        return
    failing = [e for e in entries if e[4] is False] or list(entries)
    failing.sort(key=lambda e: 0 if e[0] == "V_f" else 1)
    label, v, cfg, rec, passed, why = failing[0]
    r = _records(rec)
    if r is None:
        ax.set_title(s, fontsize=10)
        ax.text(0.5, 0.5, "run missing or failed", ha="center", va="center", transform=ax.transAxes)
        return
    i = _pitch_index(r.result.get("dof_names", []))
    good = next((_records(e[3]) for e in by_n.get(ss.scan.limit, []) if e[0] == label), None)
    curves = [(good, "0.6", 0.8, f"N = {ss.scan.limit} (passes)")] if good is not None else []
    curves.append((r, "C3", 0.9, f"N = {ss.scan.below}"))
    t0 = None
    for rec_, color, lw, lab in curves:
        a = rec_.arrays()
        t, y = a["t"] / period, a["q"][:, i]
        if envelope:
            spp = (len(t) - 1) / max(t[-1], 1e-300)
            t, y = _envelope(t, y, spp)
            ax.semilogy(t, np.maximum(y, 1e-300), lw=lw, color=color, label=lab)
            if rec_ is r:
                t0 = (t, y)
        else:
            ax.plot(t, y, lw=lw, color=color, label=lab)
    sigma_c = ss.conv.get(label, (None, None))[0]
    if envelope and t0 is not None and sigma_c is not None and len(t0[0]):
        tt = t0[0]
        ax.semilogy(tt, t0[1][0] * np.exp(sigma_c * period * (tt - tt[0])), "k--", lw=0.8, label="converged σ_c")
    if not envelope and r.result["status"] != "ok":
        qa = np.abs(r.arrays()["q"][:, i])
        lin = max(float(qa[0:max(2, len(qa) // 10)].max()), 1e-12)
        ax.set_yscale("symlog", linthresh=lin)
        ax.set_yticks(_symlog_ticks(lin, float(np.max(qa[np.isfinite(qa)], initial=lin))))
    short = ("diverged" if r.result["status"] != "ok" else "σ too high" if "above the band" in why
             else "over-damped" if "below the band" in why else why)
    ax.set_title(f"{s}: N = {ss.scan.below} at {label}: {short}", fontsize=9)
    ax.set_ylabel("|α| envelope" if envelope else "α (rad)")
    ax.legend(fontsize=7, loc="best")


def _symlog_ticks(linthresh: float, top: float) -> list[float]:
    """Ticks of a symmetric-log axis: 0 and the decades outside the linear band ``|y| < linthresh``
    (the decades inside it crowd the labels around 0)."""
    lo = math.floor(math.log10(linthresh)) + 1
    hi = math.floor(math.log10(max(top, linthresh)))  # no tick past the data (it would widen the axis)
    if hi < lo:  # no whole decade beyond the band: its edges
        return [-linthresh, 0.0, linthresh]
    step = max(1, math.ceil((hi - lo + 1) / 5))  # at most five decades a side
    decades = [10.0**k for k in range(lo, hi + 1, step)]
    return [-d for d in reversed(decades)] + [0.0] + decades


def _figures(data: SweepData, t: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan, an = data.plan, data.analysis
    files: list[Path] = []
    schemes, ns = plan["schemes"], plan["n_per_period"]
    period = 2 * math.pi / an.omega_ref
    case, solver = plan["case"]["name"], plan["solver"]["name"]
    err, against = _figure_error(t)

    if "convergence" in plan["tables"] and an.flutter:
        # Figs. 3-6: one scheme, several N, pitch against time
        fig, axes = _grid(len(schemes))
        for ax, s in zip(axes, schemes):
            finest = _records(an.flutter.get((s, ns[-1]), (None, None))[1])
            ymax = None
            if finest is not None:
                a = finest.arrays()
                ymax = 3.0 * float(np.max(np.abs(a["q"][:, _pitch_index(finest.result.get("dof_names", []))])))
            for n in _pick_ns(ns):
                rec = _records(an.flutter.get((s, n), (None, None))[1])
                if rec is None:
                    continue
                a = rec.arrays()
                i = _pitch_index(rec.result.get("dof_names", []))
                first = rec.result["runs"][0]
                ax.plot(a["t"] / period, a["q"][:, i], lw=0.9,
                        label=f"N={n}" + (" (diverged)" if first["status"] != "ok" else ""))
            if ymax and math.isfinite(ymax) and ymax > 0:
                ax.set_ylim(-ymax, ymax)
            ax.set_title(s, fontsize=10)
            ax.set_ylabel("α (rad)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
        for ax in axes[-2:]:
            ax.set_xlabel("t / T_f")
        fig.suptitle(f"{case} · {solver}: pitch at V* = {an.vstar0:.5g}, several N", fontsize=11)
        fig.tight_layout()
        files.append(_savefig(fig, out / "responses.png"))
        plt.close(fig)

        # error against N: against the solver's own converged value where the reference is another solver's
        series = {s: [(r["n_per_period"], abs(r[err])) for r in t["convergence"]
                      if r["scheme"] == s and r.get(err) is not None and r[err] != 0]
                  for s in schemes}
        files.append(_loglog_errors(plt, series, plan["search"]["xtol"], "N (steps per flutter period)",
                                    f"|V*_f / {against} - 1|", f"{case} · {solver}: convergence of the flutter speed",
                                    out / "convergence.png",
                                    t["own_uncertainty"] if err == "error_vs_converged" else None))

    if "cost" in plan["tables"] and an.flutter:
        cost = {(r["scheme"], r["n_per_period"]): r for r in t["cost"]}
        series = {}
        for s in schemes:
            pts = []
            for r in t["convergence"]:
                c = cost.get((r["scheme"], r["n_per_period"]))
                if r["scheme"] == s and r.get(err) and c and c["cpu_time_20_periods_s"]:
                    pts.append((c["cpu_time_20_periods_s"], abs(r[err])))
            series[s] = sorted(pts)
        files.append(_loglog_errors(plt, series, plan["search"]["xtol"],
                                    f"CPU seconds for {REPORT_PERIODS:g} flutter periods",
                                    f"flutter-speed error |V*_f / {against} - 1|",
                                    f"{case} · {solver}: accuracy against cost", out / "accuracy_cost.png",
                                    t["own_uncertainty"] if err == "error_vs_converged" else None))

    if "stability" in plan["tables"] and an.stability:
        # Fig. 7: the response just below each scheme's limit, as it is and as its envelope on a log scale
        for name, envelope in (("unstable.png", False), ("unstable_envelope.png", True)):
            fig, axes = _grid(len(an.stability))
            for ax, (s, ss) in zip(axes, an.stability.items()):
                _stability_panel(ax, s, ss, period, envelope)
            for ax in axes[-2:]:
                ax.set_xlabel("t / T_f")
            what = "pitch envelope (max |α| over half a period)" if envelope else "pitch"
            fig.suptitle(f"{case} · {solver}: {what} at the N just below each scheme's stability limit", fontsize=11)
            fig.tight_layout()
            files.append(_savefig(fig, out / name))
            plt.close(fig)
    return files


# =================================================================================================
# terminal and JSON
# =================================================================================================
def print_tables(data: SweepData, console=None) -> None:
    from rich.console import Console
    from rich.table import Table

    con = console or Console(soft_wrap=True)
    if console is None and not con.is_terminal:
        con = Console(soft_wrap=True, width=200)           # files and pipes: no truncated cells
    plan = data.plan
    t = tables(data)
    schemes, ns = plan["schemes"], plan["n_per_period"]
    title = f"{plan['case']['name']} · {plan['solver']['name']}"
    if "convergence" in plan["tables"]:
        tab = Table(title=f"{title}: flutter speed index V*_f (reference {_fmt(data.analysis.reference.get('vstar'), '.6g')})")
        for col in ["scheme"] + [f"N={n}" for n in ns]:
            tab.add_column(col, justify="right")
        for row in _wide(t["convergence"], schemes, ns, convergence_cell):
            tab.add_row(*row)
        con.print(tab)
        tab = Table(title=f"{title}: relative error of V*_f")
        for col in ["scheme"] + [f"N={n}" for n in ns] + ["order"]:
            tab.add_column(col, justify="right")
        for row in _wide(t["convergence"], schemes, ns, error_cell):
            tab.add_row(*row, _fmt(t["orders"].get(row[0]), ".2f"))
        con.print(tab)
    if "stability" in plan["tables"]:
        tab = Table(title=f"{title}: stability limits (smallest stable N)")
        pub, pub_cols, _ = published_limits(plan)
        for col in ("scheme", "limit", "just below", "why it fails just below", *pub_cols):
            tab.add_column(col)
        for r in t["stability"]:
            tab.add_row(r["scheme"], limit_text(r), _fmt(r["n_below"], "d"), r["failure_below"] or "—",
                        *([pub.get(r["scheme"], "—")] if pub_cols else []))
        con.print(tab)
    if "cost" in plan["tables"]:
        tab = Table(title=f"{title}: wall time of {REPORT_PERIODS:g} flutter periods (s)")
        for col in ["scheme", "solves/step"] + [f"N={n}" for n in ns]:
            tab.add_column(col, justify="right")
        by = {(r["scheme"], r["n_per_period"]): r for r in t["cost"]}
        for s in schemes:
            fs = next((by[(s, n)]["fluid_solves_per_step"] for n in ns if (s, n) in by
                       and by[(s, n)]["fluid_solves_per_step"] is not None), None)
            tab.add_row(s, _fmt(fs, ""), *[_fmt(by[(s, n)]["wall_time_20_periods_s"], ".3g") if (s, n) in by else ""
                                          for n in ns])
        con.print(tab)
    if data.missing or data.corrupt:
        con.print(f"incomplete: {len(data.missing)} units missing, {len(data.corrupt)} corrupt")


def as_json(data: SweepData) -> dict:
    t = tables(data)
    from benchsuite.store import json_safe

    return json_safe({"case": data.plan["case"]["name"], "solver": data.plan["solver"]["name"],
                      "schemes": data.plan["schemes"], "n_per_period": data.plan["n_per_period"],
                      "reference": data.analysis.reference, "tables": {k: t[k] for k in data.plan["tables"]},
                      "observed_orders": t["orders"],
                      "difference_orders": {k: {"order": p, "extrapolated": v} for k, (p, v) in t["difference_orders"].items()},
                      "missing": data.missing, "corrupt": data.corrupt})
