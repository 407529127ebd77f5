"""The rows of the report's tables, one dict per scheme and N (or per stability run), from the analysis.

The convergence rows here are the raw ones, errors against the reference only; the errors against
the solver's own converged value are added by :func:`benchsuite.report.tables.convergence_rows`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from benchsuite.analysis import tail_mode
from benchsuite.report.data import SweepData, ok_record, stability_limits
from benchsuite.store import Record
from benchsuite.flutter import growing_run, is_parasitic
from benchsuite.sweep import is_failed, root_status


REPORT_PERIODS = 20.0   # the paper's Table 2 times 20 flutter periods


GROWING_KEYS = ("kind", "vstar", "lowest_vstar", "frequency", "frequency_ratio", "nearest_mode", "parasitic",
                "highest_mode_samples")


def growing_mode(res: dict, n: int, omega_ref: float, natural: tuple) -> dict:
    """Of a flutter search that found no flutter point, the mode that grows: its frequency (units of
    the structure's reference frequency), that over the flutter frequency, the in-vacuo mode nearest it
    (1-based) and whether it is parasitic (outside ``PARASITIC_BAND`` times ``omega_ref``); and the
    samples a period of the highest structural mode at this N (``N omega_ref / omega_max``).

    For a parasitic root the mode growing beyond it (the record's ``growing_frequency``, else found
    again from the runs); where the response grows at every speed, the mode of the lowest-speed run
    (the one that grows even there)."""
    runs = res.get("runs") or []
    root = res.get("flutter_speed_index")
    w = res.get("growing_frequency") if root is not None else None
    where = root
    if w is None and runs and all("search_growth_rate" in r for r in runs):
        where = root if root is not None else min(r["vstar"] for r in runs)
        w = growing_run(runs, where)["frequency"]
    out = {"kind": "parasitic root" if root is not None else "grows at every V*", "vstar": where,
           "lowest_vstar": min((r["vstar"] for r in runs), default=None), "frequency": None,
           "frequency_ratio": None, "nearest_mode": None, "parasitic": None,
           "highest_mode_samples": n * omega_ref / max(natural) if natural else None}
    if w is not None and np.isfinite(w) and w > 0:    # (a non-oscillating mode has no nearest mode)
        out.update(frequency=float(w), frequency_ratio=float(w) / omega_ref, parasitic=bool(is_parasitic(w, omega_ref)))
        if natural:
            out["nearest_mode"] = 1 + int(np.argmin([abs(np.log(w / m)) for m in natural]))
    return out


def record_tail(rec: Record) -> dict | None:
    """:func:`~benchsuite.analysis.tail_mode` of a stored run's history; ``None`` where it has none
    (or an unreadable one)."""
    try:
        a = rec.arrays()
        return tail_mode(a["t"], a["q"]) if "t" in a and "q" in a else None
    except (OSError, KeyError, ValueError, np.linalg.LinAlgError):
        return None


def run_mode(rec: Any, natural: tuple) -> dict:
    """Of one stability run that grows or diverged, the mode that grows: its frequency (the run's
    identified one; for a run that diverged too soon to identify one, :func:`~benchsuite.analysis.tail_mode`
    of its stored history), the coordinate that carries it (where the history says), the in-vacuo
    structural mode nearest in frequency (1-based) and whether it turns at the step's Nyquist
    frequency ``pi / dt`` (within 5 %: it changes sign every step, a time integrator's parasitic root);
    and the steps a period of the highest structural mode (below 2, that mode's frequency is above the
    step's Nyquist frequency and a frequency identified from the steps is aliased)."""
    out = {"frequency": None, "coordinate": None, "nearest_mode": None, "nyquist": None, "growth_per_step": None,
           "highest_mode_samples": None}
    r = ok_record(rec)
    if r is None:
        return out
    w, dt = r.result.get("frequency"), r.result.get("dt")
    if dt and natural:
        out["highest_mode_samples"] = float(2.0 * np.pi / (max(natural) * dt))
    tail = record_tail(r)
    g = r.result.get("growth_rate")
    identified = w is not None and np.isfinite(w) and w > 0
    if identified:                                   # the run's own fit, over its last periods
        if g is not None and np.isfinite(g) and dt:
            out["growth_per_step"] = float(np.exp(g * dt))
    elif tail is not None:
        w = tail["omega"]
        out["growth_per_step"] = float(tail["growth_per_sample"] ** ((dt or tail["dt"]) / tail["dt"]))
        if dt and abs(tail["dt"] / dt - 1.0) > 1e-6:
            dt = None                                # sampled every k-th step: the step's Nyquist is not seen
    # the coordinate carrying it, where the tail's mode is the one named (a tail fit of a run that
    # barely grows may be another mode's)
    if tail is not None and (not identified or abs(tail["omega"] - w) <= 0.1 * w):
        names = r.result.get("dof_names") or []
        i = tail["coordinate"]
        out["coordinate"] = names[i] if i < len(names) else f"q{i + 1}"
    if w is not None and np.isfinite(w) and w > 0:
        out["frequency"] = float(w)
        if natural:
            out["nearest_mode"] = 1 + int(np.argmin([abs(np.log(w / m)) for m in natural]))
        if dt:
            out["nyquist"] = bool(abs(w * dt / np.pi - 1.0) <= 0.05)
    return out


def search_bracket(runs: list[dict]) -> dict:
    """Of a search's runs so far, ``bracket_low``: the highest V* whose response decays, and
    ``bracket_high``: the lowest above it whose response grows (or diverged); ``None`` where there is none."""
    def grows(r: dict) -> bool | None:
        if r.get("status") == "diverged":
            return True
        g = r.get("growth_rate")
        return None if g is None or not np.isfinite(g) else g > 0

    decays = [r["vstar"] for r in runs if grows(r) is False]
    low = max(decays, default=None)
    above = [r["vstar"] for r in runs if grows(r) and (low is None or r["vstar"] > low)]
    return {"bracket_low": low, "bracket_high": min(above, default=None)}


def raw_convergence_rows(data: SweepData) -> list[dict]:
    """One row per scheme and N: status, flutter speed index, frequency, error against the reference."""
    an = data.analysis
    ref = an.reference.get("vstar")
    limits = stability_limits(data)
    rows = []
    for (scheme, n), (cfg, rec) in an.flutter.items():
        row: dict[str, Any] = {"scheme": scheme, "n_per_period": n, "status": "missing", "flutter_speed_index": None,
                               "flutter_frequency": None, "relative_error": None, "reference_flutter_speed_index": ref,
                               "raw_root": None, "below_stability_limit": None, "search_runs": None,
                               "search_wall_time_s": None, "search_cpu_time_s": None, "error": "",
                               "bracket_low": None, "bracket_high": None,
                               **{f"growing_{k}": None for k in GROWING_KEYS}}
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
            elif status == "unstable":
                row.update({f"growing_{k}": v for k, v in
                            growing_mode(res, n, an.omega_ref, an.natural_frequencies).items()})
        elif (scheme, n) in data.partial:          # a search part way: its runs so far and its bracket
            runs = data.partial[(scheme, n)]
            row.update(search_runs=len(runs), search_wall_time_s=sum(r.get("wall_time_s") or 0.0 for r in runs),
                       search_cpu_time_s=sum(r.get("cpu_time_s") or 0.0 for r in runs), **search_bracket(runs))
        if scheme in limits:
            lim = limits[scheme]
            row["below_stability_limit"] = bool(lim is None or n < lim)
        rows.append(row)
    return rows


def stability_rows(data: SweepData) -> list[dict]:
    an = data.analysis
    rows = []
    conds = [c[0] for c in an.conditions]
    for scheme, ss in an.stability.items():
        acc, acc_below, acc_passing = ss.accuracy()
        stab, stab_below, stab_passing = ss.stability()
        row: dict[str, Any] = {"scheme": scheme, "status": ss.status, "stability_status": ss.bounded_status,
                               "stability_limit": stab, "stability_n_below": stab_below, "stability_why_below": "",
                               "growing_frequency_below": None, "stability_passing_below": stab_passing,
                               "accuracy_limit": acc, "n_min": ss.scan.grid[0], "n_max": ss.scan.grid[-1],
                               "n_below": acc_below, "accuracy_passing_below": acc_passing,
                               "failure_below": "", "runs": sum(len(e) for _, e, _ in ss.trail)}
        natural = data.analysis.natural_frequencies
        row["highest_mode_samples_at_limit"] = (stab * an.omega_ref / max(natural) if stab is not None and natural
                                                and ss.bounded_status == "done" else None)
        failing = [n for n, label, v, cfg, rec, passed, why in ss.bounded_trail if passed is False]
        row["stability_failing_so_far"] = max(failing, default=None)     # while the scan is pending
        for n, label, v, cfg, rec, passed, why in ss.bounded_trail:
            if n == stab_below and passed is False:
                row["stability_why_below"] = why
                mode = run_mode(rec, data.analysis.natural_frequencies)
                row["growing_frequency_below"] = mode["frequency"]
                row.update({f"growing_{k}_below": mode[k] for k in ("coordinate", "nearest_mode", "nyquist")})
        for label in conds:
            sc, wc = ss.conv.get(label, (None, None))
            row[f"converged_growth_rate[{label}]"] = sc
            row[f"converged_frequency[{label}]"] = wc
        by_n = {n: (entries, passed) for n, entries, passed in ss.trail}
        if acc in by_n:
            for label, v, cfg, rec, passed, why in by_n[acc][0]:
                r = ok_record(rec)
                row[f"growth_rate_at_limit[{label}]"] = r.result.get("growth_rate") if r else None
        if acc_below in by_n:
            why = [f"{label}: {w}" for label, v, cfg, rec, passed, w in by_n[acc_below][0] if passed is False]
            row["failure_below"] = "; ".join(why)
        if ss.status == "failed":
            errs = {e[3].result.get("error", "") for _, entries, _ in ss.trail for e in entries
                    if isinstance(e[3], Record) and is_failed(e[3])}
            row["failure_below"] = "run failed: " + "; ".join(sorted(errs))
        rows.append(row)
    return rows


def stability_run_rows(data: SweepData) -> list[dict]:
    """Every run of both scans and its verdict: ``scan`` ``stability`` (the run stays bounded, the
    paper's limit) or ``accuracy`` (within the band, at both conditions); a run both scans asked for
    is a row of each.  Where a run grows or diverged, the mode that grows (:func:`run_mode`)."""
    natural = data.analysis.natural_frequencies
    rows = []

    def row(scan: str, scheme: str, n: int, label: str, v: float, rec: Any, p: bool | None, why: str,
            n_passed: bool | None) -> dict:
        r = ok_record(rec)
        grows = r is not None and (r.result.get("status") != "ok" or (r.result.get("growth_rate") or 0.0) > 0.0)
        mode = run_mode(rec, natural) if grows else {}
        return {"scan": scan, "scheme": scheme, "n_per_period": n, "condition": label, "vstar": v,
                "status": (r.result["status"] if r else ("failed" if is_failed(rec) else "missing")),
                "growth_rate": r.result.get("growth_rate") if r else None,
                "frequency": r.result.get("frequency") if r else None,
                "growing_coordinate": mode.get("coordinate"), "growing_frequency": mode.get("frequency"),
                "growth_per_step": mode.get("growth_per_step"), "nearest_structural_mode": mode.get("nearest_mode"),
                "nyquist": mode.get("nyquist"), "highest_mode_samples": mode.get("highest_mode_samples"), "passed": p, "why": why, "n_passed": n_passed,
                "wall_time_s": r.result.get("wall_time_s") if r else None}

    for scheme, ss in data.analysis.stability.items():
        for n, label, v, cfg, rec, passed, why in ss.bounded_trail:
            rows.append(row("stability", scheme, n, label, v, rec, passed, why, passed))
        for n, entries, passed in ss.trail:
            for label, v, cfg, rec, p, why in entries:
                rows.append(row("accuracy", scheme, n, label, v, rec, p, why, passed))
    return rows


def cost_rows(data: SweepData) -> list[dict]:
    """Per scheme and N: wall and CPU time of 20 flutter periods, fluid solves a step, time per fluid solve,
    and per flutter period the fluid solves, the flow solver's pseudo-iterations and the CPU seconds.

    Times are medians over the flutter search's runs that did not diverge (where every run diverged, over
    those, up to where each stopped: ``timed_from`` says which), per step, times ``20 N``
    steps; time per fluid solve is the coupled wall time of a run over its fluid solves, and the flow
    solver's own share (``fluid_time_per_solve_us``).  Per flutter period: the same medians per step
    times ``N`` (fluid solves without the start-up's; pseudo-iterations ``None`` for a flow solver that
    iterates none, as a linear model).
    """
    rows = []
    for (scheme, n), (cfg, rec) in data.analysis.flutter.items():
        r = ok_record(rec)
        row: dict[str, Any] = {"scheme": scheme, "n_per_period": n, "family": None, "fluid_solves_per_step": None,
                               "wall_time_20_periods_s": None, "cpu_time_20_periods_s": None,
                               "time_per_fluid_solve_us": None, "fluid_time_per_solve_us": None,
                               "measured_fluid_solves_per_step": None, "fluid_solves_per_period": None,
                               "pseudo_iterations_per_period": None, "cpu_time_per_period_s": None, "runs_timed": 0,
                               "timed_from": None}
        if r is not None:
            info = r.result.get("scheme_info", {})
            row["family"] = info.get("family")
            row["fluid_solves_per_step"] = info.get("fluid_solves_per_step")
            timed = [x for x in r.result["runs"] if x["steps"] > 0 and x["fluid_solves"] > 0]
            ok = [x for x in timed if x["status"] == "ok"] or timed     # every run diverged: time those
            row["timed_from"] = None if not ok else ("bounded" if ok[0]["status"] == "ok" else "diverged")
            if ok:
                steps = REPORT_PERIODS * n
                row["wall_time_20_periods_s"] = float(np.median([x["wall_time_s"] / x["steps"] for x in ok])) * steps
                row["cpu_time_20_periods_s"] = float(np.median([(x.get("cpu_time_s") or 0.0) / x["steps"] for x in ok])) * steps
                row["time_per_fluid_solve_us"] = float(np.median([x["wall_time_s"] / x["fluid_solves"] for x in ok])) * 1e6
                row["fluid_time_per_solve_us"] = float(np.median([x["fluid_wall_time_s"] / x["fluid_solves"] for x in ok])) * 1e6
                row["measured_fluid_solves_per_step"] = float(np.median(
                    [(x["fluid_solves"] - x.get("startup_fluid_solves", 0)) / x["steps"] for x in ok]))
                row["fluid_solves_per_period"] = row["measured_fluid_solves_per_step"] * n
                row["cpu_time_per_period_s"] = row["cpu_time_20_periods_s"] / REPORT_PERIODS
                pseudo = [x["pseudo_iterations"] / x["steps"] for x in ok if x.get("pseudo_iterations")]
                if pseudo:
                    row["pseudo_iterations_per_period"] = float(np.median(pseudo)) * n
                row["runs_timed"] = len(ok)
        rows.append(row)
    return rows
