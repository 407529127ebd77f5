"""``report.md`` and the CSV tables of a sweep: the header (command, date, commit, machine), the
stability criterion in words, the tables; :func:`write_reports` writes them with the figures."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from benchsuite.report.data import SweepData
from benchsuite.report.estimates import (CERTAINTY_WINDOW, EXTRAPOLATION_ORDERS, converged_estimates, growth_slope,
                                         order_text, resolution)
from benchsuite.report.figures import draw_figures
from benchsuite.report.rows import REPORT_PERIODS
from benchsuite.report.tables import (all_tables, convergence_cell, error_cell, fmt, limit_text, markdown_table,
                                      published_limits, stability_cell, wide)
from benchsuite.store import Record, atomic_write_text, git_commit, machine_info
from benchsuite.sweep import PARASITIC_BAND, Analysis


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


def stability_text(plan: dict) -> str:
    """What the stability limit is (the paper's sense), before the accuracy criterion."""
    st = plan["stability"]
    return (f"The **stability limit** is the paper's: the smallest N from which the response at V\\* = "
            f"{st['fraction']:g} V_f stays bounded over its {st['periods']:g} flutter periods (no divergence, and "
            f"its fastest-growing identified mode does not grow, σ ≤ 0); where the run just below it grows, the "
            f"growing mode's frequency ω tells a parasitic mode (far from ω_f) from the flutter mode: the run's "
            f"identified one, or where it diverged too soon for that, a two-pole fit of the last steps of the "
            f"coordinate that grew the most (ω = π/Δt: it changes sign every step), with the structural mode "
            f"nearest in frequency (stability_runs.csv has each run's, and the steps a period of the highest "
            f"structural mode: below 2, its frequency is above the step's Nyquist frequency and ω is aliased). "
            f"While a scan is pending, the largest N found unstable so far. The **accuracy limit** asks more (below).")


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
        f"A scheme passes the accuracy criterion at N when its runs at **V\\* = {st['fraction']:g} V_f** (sub-critical) and at **V\\* = V_f** "
        f"(the flutter point), each {st['periods']:g} flutter periods long from the case's perturbation, both "
        f"(1) stay bounded (no divergence: max|E| < {plan['divergence_factor']:g} × its initial value) and "
        f"(2) agree in growth rate with the converged response: the identified (matrix-pencil) growth rate σ "
        f"lies within σ_c − {st['damping_tolerance']:g} s ≤ σ ≤ σ_c + {st['tolerance']:g} s, s = |σ_c({st['fraction']:g} V_f)| "
        f"(growth beyond the converged response is instability; extra numerical damping is an error of accuracy, "
        f"tolerated up to {1 + st['damping_tolerance']:g} × the converged damping). "
        f"V_f = {fmt(ref.get('vstar'), '.6g')} ({ref.get('source', '—')}); σ_c: {conv_src}. "
        + _speed_equivalent(plan, an) +
        f"The limit is the smallest N that passes: N is scanned up a ×{st['grid_ratio']:g} grid from the scheme's "
        f"minimum (at least 4) to the finest N of the sweep, a pass counts once the next grid point passes too, "
        f"and the limit is bisected between the last failing N and that grid point (this assumes that stability, "
        f"once reached, persists at larger N; that is checked at the grid points only)."
    )


def _csv(path: Path, rows: list[dict]) -> Path:
    import pandas as pd

    atomic_write_text(path, pd.DataFrame(rows).to_csv(index=False))
    return path


def _header(data: SweepData, command: str) -> list[str]:
    plan = data.plan
    mi = machine_info()
    recs = [rec for (cfg, rec) in data.analysis.flutter.values()]
    for ss in data.analysis.stability.values():
        recs += [e[3] for _, entries, _ in ss.trail for e in entries] + [t[4] for t in ss.bounded_trail]
    metas = list({rec.key: rec.meta for rec in recs if isinstance(rec, Record)}.values())   # each unit once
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
        *[f"- Published: {note}" for note in (plan.get("published") or {}).get("notes", [])],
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
        if plan.get("seed") == "coarser":
            seeded = [f"{s} at N = {n} from {cfg['vstar_guess']:.6g}"
                      for (s, n), (cfg, _) in sorted(data.analysis.flutter.items())
                      if cfg["vstar_guess"] != data.analysis.vstar0]
            out += ("each at a finer N seeded from the scheme's root at the coarser N, its distance from the start "
                    f"shrunk by the scheme's order ({', '.join(seeded) or 'none moved from the start'}); ")
    if "stability" in plan["tables"]:
        out += f"stability runs of {plan['stability']['periods']:g} periods; "
    return out


def _per_period_table(by: dict, schemes: list[str], ns: list[int]) -> list[str]:
    """Per flutter period, each scheme and N: fluid solves, the flow solver's pseudo-iterations (where it
    iterates) and CPU seconds, the measure of cost that the machine's load does not move."""
    pseudo = any(r["pseudo_iterations_per_period"] for r in by.values())

    def cell(r: dict | None) -> str:
        if r is None or r["fluid_solves_per_period"] is None:
            return "—"
        parts = [fmt(r["fluid_solves_per_period"], ".0f")]
        if pseudo:
            parts.append(fmt(r["pseudo_iterations_per_period"], ".0f"))
        return " / ".join(parts + [fmt(r["cpu_time_per_period_s"], ".3g")]) + ("‡" if r.get("timed_from") == "diverged" else "")

    what = "fluid solves / pseudo-iterations / CPU s" if pseudo else "fluid solves / CPU s"
    return [f"Per flutter period ({what}; medians a step over the search's bounded runs (‡: its diverged ones), times N, without the "
            "start-up's solves):", "",
            markdown_table(["scheme"] + [f"N={n}" for n in ns], [[s] + [cell(by.get((s, n))) for n in ns] for s in schemes]),
            ""]


def _timed(row: dict | None, key: str) -> str:
    """A cost row's time ``key`` (``‡`` where it comes from diverged runs, every run of the search diverging)."""
    if row is None:
        return ""
    return fmt(row[key], ".3g") + ("‡" if row[key] is not None and row.get("timed_from") == "diverged" else "")


def unit_cost_cell(row: dict) -> str:
    """A flutter unit's runs and wall time (``4 runs, 2,345 s``), else its status."""
    if row.get("search_runs") is None:
        return row["status"]
    runs = f"{row['search_runs']} run" + ("s" if row["search_runs"] != 1 else "")
    wall, cpu = row["search_wall_time_s"], row.get("search_cpu_time_s")
    text = f"{runs}, {wall:,.0f} s" + (f" (CPU/wall {cpu / wall:.2f})" if cpu and wall else "")
    if row["status"] == "missing":              # a search part way: how far it got
        text = text.replace(f"{runs}, ", f"{runs} so far, ", 1)
        lo, hi = row.get("bracket_low"), row.get("bracket_high")
        if lo is not None and hi is not None:
            text += f"; root in [{lo:.6g}, {hi:.6g}]"
        elif lo is not None or hi is not None:
            text += "; decays up to V\\* = " + f"{lo:.6g}" if lo is not None else "; grows from V\\* = " + f"{hi:.6g}"
    return text


def pieces_text(data: SweepData) -> list[str]:
    """The sweep calls that computed units (the store's ``pieces.jsonl``): each one's plan estimate for
    the units it computed against what they took, so a reader sees how far to trust a plan."""
    if not data.pieces:
        return []

    def hours(x: Any) -> str:
        return "—" if x is None else (f"{x / 3600:.2f} h" if x >= 360 else f"{x:.0f} s")

    body = []
    for p in data.pieces:
        prov = p.get("provenance") or {}
        est, took = p.get("estimated_unit_s"), p.get("unit_s")
        ratio = f"{took / est:.2f}" if est and took else "—"
        extra = [f"{p[k]} {k}" for k in ("failed", "unplanned", "unestimated") if p.get(k)]
        state = p.get("state")
        partial = p.get("partial_runs", 0)
        runs = f"{partial} run{'s' if partial != 1 else ''} of searches left part way ({hours(p.get('partial_run_s'))})"
        how = {"running": "; running (no end yet)", "unknown": "; no end logged (another host's: running or stopped)",
               }.get(state, "; stopped before its end" if p.get("stopped") else "")
        body.append([str(p.get("started") or "?"), str(prov.get("hostname", "?")),
                     f"{p.get('workers', '?')} × {p.get('threads', '?')}",
                     f"{p.get('computed', 0)}" + (f" ({', '.join(extra)})" if extra else "") + how
                     + (f", {runs}" if how else ""),
                     hours(est), hours(took), ratio,
                     hours(p.get("wall_time_s")) + (" (to its last record)" if how and p.get("wall_time_s") is not None
                                                    else "")])
    return ["## The sweep's pieces: its plan against what it took", "",
            "Each call of `benchsuite sweep` that set out to compute units (the store's `pieces.jsonl`): its workers × the flow "
            "solver's threads a worker, the units it computed, the plan's estimate for those units and what they "
            "took (each unit's own wall time, summed: worker-seconds, without waiting for units held elsewhere), "
            "their ratio (the plan is asked to be within a factor of 2), and the call's whole wall time. "
            "Units a stability scan added after the plan was printed (`unplanned`) and units the plan could not "
            "estimate (`unestimated`) are not in the ratio, nor are units that failed. A call stopped before its end "
            "(interrupted, killed, or the machine stopped) is accounted from the records it stored, which carry its "
            "id; the runs of the searches it left part way are counted apart, as they resume in a later call.", "",
            markdown_table(["started", "host", "workers × threads", "units computed", "estimated", "took",
                            "took / estimated", "call's wall time"], body), ""]


def growing_modes_text(rows: list[dict], an) -> list[str]:
    """Where a search found no flutter point, the mode that grows: a flutter mode or a parasitic one."""
    bad = [r for r in rows if r["status"] == "unstable" and r.get("growing_kind")]
    if not bad:
        return []
    natural = an.natural_frequencies
    modes = ", ".join(f"{i + 1}: {w:.4g}" for i, w in enumerate(natural))
    out = []
    for r in bad:
        w = r["growing_frequency"]
        where = (f"root at V\\* = {r['growing_vstar']:.6g}" if r["growing_kind"] == "parasitic root"
                 else f"grows down to V\\* = {fmt(r['growing_lowest_vstar'], '.4g')}")
        mode = "—" if r["growing_nearest_mode"] is None else \
            f"{r['growing_nearest_mode']} ({natural[r['growing_nearest_mode'] - 1]:.4g})" + \
            ("; above every mode" if w is not None and natural and w > 1.2 * max(natural) else "")
        verdict = "—" if r["growing_parasitic"] is None else ("parasitic" if r["growing_parasitic"] else "the flutter band")
        out.append([r["scheme"], fmt(r["n_per_period"], "d"), where, fmt(w, ".4g"), fmt(r["growing_frequency_ratio"], ".3g"),
                    mode, fmt(r["growing_highest_mode_samples"], ".3g"), verdict])
    return ["Where a search found no flutter point (`unstable`), the mode that grows: its frequency (units of the "
            "structure's reference frequency, as ω_f = " + f"{an.omega_ref:.4g}), that over ω_f, the in-vacuo "
            f"structural mode nearest it (the structure's natural frequencies, {modes}), the samples a period of "
            f"the highest structural mode at that N (N ω_f / ω_max), and whether it turns in the flutter band "
            f"({PARASITIC_BAND[0]:g}–{PARASITIC_BAND[1]:g} × ω_f) or outside it (a parasitic, numerical mode). Where "
            "the response grows at every speed, the mode of the lowest-speed run; for a parasitic root, the mode "
            "growing just beyond it.", "",
            markdown_table(["scheme", "N", "search", "growing mode's ω", "ω / ω_f", "nearest structural mode",
                            "highest-mode samples", "turns in"], out), ""]


def write_reports(data: SweepData, reports_root: str | Path, command: str | None = None) -> list[Path]:
    """Write ``report.md``, the CSV tables and the figures under ``reports_root/<case>/<solver>/``."""
    plan = data.plan
    out = Path(reports_root) / plan["case"]["name"] / plan["solver"]["name"]
    out.mkdir(parents=True, exist_ok=True)
    command = command or "benchsuite report"
    t = all_tables(data)
    an = data.analysis
    files: list[Path] = []
    md = _header(data, command)
    if data.missing or data.corrupt:
        where = (": each one's runs so far and bracket in the table of the searches' runs"
                 if "convergence" in plan["tables"] else "")
        part = (f" ({len(data.partial)} of them flutter searches part way, {sum(map(len, data.partial.values()))} "
                f"runs stored{where})" if data.partial else "")
        md += ["> **Incomplete:** " + f"{len(data.missing)} units missing{part}, {len(data.corrupt)} corrupt "
               + ("(the units its pieces have not run yet; the same command without `--stored-only` computes them)."
                  if "--stored-only" in command else "(rerun `benchsuite sweep` with the same options to complete)."),
               ""]
    schemes, ns = plan["schemes"], plan["n_per_period"]
    if "convergence" in plan["tables"]:
        ref = an.reference
        md += ["## Convergence of the flutter speed index (the paper's Table 1)", "",
               f"Flutter speed index V\\*_f per scheme and N (steps per flutter period). `unstable`: the response grows at "
               f"every V\\* down to {plan['search']['vmin_factor']:g} × the start, or the only root found is that of a "
               f"parasitic mode (its frequency outside {PARASITIC_BAND[0]:g}–{PARASITIC_BAND[1]:g} × ω_f); † : N below the "
               f"scheme's stability limit (see below).", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns], wide(t["convergence"], schemes, ns, convergence_cell)),
               "",
               f"Relative error against V\\*_f = {fmt(ref.get('vstar'), '.8g')} ({ref.get('source', '—')}), "
               f"and the observed order (slope of log|error| against log N over the three finest N whose "
               f"errors are of one sign, shrink with N and lie above {10 * resolution(plan['search']['xtol']):g}, ten "
               f"times the roots' resolution; `pre-asymptotic` where the fit's two local orders differ by more than "
               f"a quarter, or the fit is more than half an order above the scheme's declared one):", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns] + ["order"],
                              [r + [order_text(t["orders"].get(r[0]), t["orders_asymptotic"].get(r[0]))] for r in
                               wide(t["convergence"], schemes, ns, error_cell)]),
               ""]
        md += growing_modes_text(t["convergence"], an)
        md += ["Each flutter unit's search: its runs and their wall time in seconds (as the runs ran: one per "
               "worker process, beside whatever else the machine ran), and their CPU time over wall time (about 1 "
               "for a run on one thread, up to the thread count where more ran it):", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns], wide(t["convergence"], schemes, ns, unit_cost_cell)),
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
                                  [r + [fmt(t["difference_orders"].get(r[0], (None, None))[0], ".2f"),
                                        fmt(t["difference_orders"].get(r[0], (None, None))[1], ".6g")]
                                   for r in wide(t["convergence"], schemes, ns,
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
        md += ["## Stability and accuracy limits", "", stability_text(plan), "", criterion_text(plan, an), "", *pub_note,
               markdown_table(["scheme", "stability limit (growing mode just below)", "highest mode's steps a period there",
                               "accuracy limit", "just below", "why it fails accuracy just below", *pub_cols],
                              [[r["scheme"], stability_cell(r), fmt(r["highest_mode_samples_at_limit"], ".3g"),
                                limit_text(r), fmt(r["n_below"], "d"),
                                r["failure_below"] or "—", *([pub.get(r["scheme"], "—")] if pub_cols else [])]
                               for r in t["stability"]]), "",
               "`*`: a tested N under the limit passes too (passing is not monotone there; the limit is the N from "
               "which every tested N passes). The published limits are the paper's stability limits: compare them "
               "with the stability limit. The highest structural mode's steps a period at the stability limit, "
               "N ω_f / ω_max: the paper's Fig. 11 finds the instability where these are fewest.", "",
               "Responses at the N just below each accuracy limit, at the condition that fails there (red), beside "
               "the run at the limit (grey), the paper's Fig. 7. Every stability run and its verdicts is in "
               "stability_runs.csv.", "",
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
            body.append([s, (first or {}).get("family") or "—", fmt((first or {}).get("fluid_solves_per_step"), "")]
                        + [_timed(by.get((s, n)), "wall_time_20_periods_s") for n in ns]
                        + [fmt(float(np.median(per_solve)) if per_solve else None, ".3g"),
                           fmt(float(np.median(fluid)) if fluid else None, ".3g")])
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
                cells.append(fmt(float(np.mean(vals)) if vals else None, ".3g"))
            gbody.append([f"{k} ({', '.join(members)})"] + cells)
        cpu_body = [[s] + [_timed(by.get((s, n)), "cpu_time_20_periods_s") for n in ns] for s in schemes]
        md += ["## Cost (the paper's Table 2)", "",
               f"Wall time of {REPORT_PERIODS:g} flutter periods in seconds (median time a step over the flutter search's "
               f"runs that stayed bounded, times {REPORT_PERIODS:g} N; ‡: every run of the search diverged, timed up to "
               "where each stopped), fluid solves a step, and time per fluid solve: "
               "the coupled step's wall time over its fluid solves, and the flow solver's own share. Runs ran one per "
               "worker process on the threads its flow solver was given (each unit's CPU time over wall time, in the "
               "searches' table above, shows how many it used); wall times on a shared machine are noisy.", "",
               markdown_table(["scheme", "family", "fluid solves/step"] + [f"N={n}" for n in ns]
                              + ["µs per fluid solve", "flow's µs per solve"], body), "",
               "Grouped by fluid solves a step, as in the paper (mean over the group's schemes):", "",
               markdown_table(["fluid solves/step"] + [f"N={n}" for n in ns], gbody), "",
               f"CPU time of {REPORT_PERIODS:g} flutter periods in seconds (the worker's own CPU time, which other "
               "load on the machine does not inflate as it does wall time):", "",
               markdown_table(["scheme"] + [f"N={n}" for n in ns], cpu_body), "",
               *_per_period_table(by, schemes, ns),
               "![accuracy against cost](accuracy_cost.png)", ""]
        files.append(_csv(out / "cost.csv", t["cost"]))
    md += pieces_text(data)
    if "convergence" in plan["tables"]:
        md += ["## Figures", "", "![error against N](convergence.png)", "",
               f"Pitch response at V\\* = {an.vstar0:.6g} (where every flutter search starts), several N per scheme "
               "(the paper's Figs. 3-6):", "", "![responses](responses.png)", ""]
    figs = draw_figures(data, t, out)
    files += figs
    report = out / "report.md"
    atomic_write_text(report, "\n".join(md) + "\n")
    return [report] + files
