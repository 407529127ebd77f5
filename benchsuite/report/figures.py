"""The report's figures: responses at several N (the paper's Figs. 3-6), the runs just below each stability
limit (Fig. 7) and their envelopes, error against N, accuracy against cost."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from benchsuite.report.data import SweepData, ok_record
from benchsuite.report.rows import REPORT_PERIODS, record_tail
from benchsuite.store import atomic_write_bytes


def _coordinate(dof_names: list[str], rec=None) -> tuple[int, str]:
    """The coordinate a response figure draws and its name: the pitch where the structure has one (a
    pitch-plunge section), else, of a run that grows, the coordinate that grew the most
    (:func:`~benchsuite.report.rows.record_tail`), else the first (a modal structure's first mode)."""
    for i, name in enumerate(dof_names):
        if name.lower() in ("alpha", "pitch", "theta"):
            return i, "α"
    i = 0
    m = record_tail(rec) if rec is not None else None
    if m is not None:
        i = m["coordinate"]
    return i, (dof_names[i] if i < len(dof_names) else f"q{i + 1}")


def _unit(name: str) -> str:
    return f"{name} (rad)" if name == "α" else name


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


#: twenty distinct colours (tab20's dark shades, then its light ones) and ten markers: fourteen schemes,
#: or a third party's twentieth, each get a colour and a marker of their own
_COLOURS = [f"tab20:{i}" for i in (*range(0, 20, 2), *range(1, 20, 2))]
_MARKERS = "osD^v<>pPX"


def _series_style(k: int) -> dict:
    """Line style of the ``k``-th scheme: its own colour and marker up to twenty schemes, then the same
    again with another dash."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    colour = cmap(int(_COLOURS[k % 20].split(":")[1]))
    return dict(color=colour, marker=_MARKERS[(k + k // 10) % 10], ls=("-", "--", "-.", ":")[(k // 20) % 4])


def _loglog_errors(plt, series: dict[str, list[tuple[float, float]]], xtol: float, xlabel: str, ylabel: str,
                   title: str, path: Path, noise: float | None = None, xticks: list | None = None) -> Path:
    """One log-log figure of flutter-speed errors, a line per scheme, with the root tolerance and, where
    the errors are against the solver's own converged value, that value's uncertainty (``noise``);
    ``xticks``: label these x values (the N used) rather than the decades alone."""
    fig, ax = plt.subplots(figsize=(8.0 + 0.15 * max(0, len(series) - 8), 4.5), layout="constrained")
    for k, (s, pts) in enumerate(series.items()):
        if pts:
            x, y = zip(*pts)
            ax.loglog(x, y, **_series_style(k), ms=4, label=s)
    ax.axhline(xtol, color="0.5", ls=":", lw=0.8, label="root tolerance")
    if noise is not None:
        ax.axhline(noise, color="0.3", ls="--", lw=0.8, label="own value's uncertainty")
    if xticks:
        from matplotlib.ticker import NullFormatter

        ax.set_xticks(sorted(set(xticks)), [str(x) for x in sorted(set(xticks))])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,  # beside, not over, the lines
              ncols=1 if len(series) <= 16 else 2)
    ax.set_title(title, fontsize=10)
    saved = _savefig(fig, path)
    plt.close(fig)
    return saved


def _grid(n: int):
    """Panels for ``n`` schemes, two a row, laid out so that the figure's title and the panels' titles
    never overlap (constrained layout)."""
    import matplotlib.pyplot as plt

    cols = 2 if n > 1 else 1
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(6.2 * cols, 2.4 * rows + 0.6), squeeze=False, layout="constrained")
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
    limit, below, _ = ss.accuracy()           # the table's limit (the claim about every tested N)
    by_n = {n: entries for n, entries, _ in ss.trail}
    entries = by_n.get(below) if below is not None else None
    if not entries:
        msg = f"stable at every N tried (from N = {ss.scan.grid[0]})" if ss.status == "done" else f"no limit: {ss.status}"
        ax.set_title(s, fontsize=10)
        ax.text(0.5, 0.5, msg, ha="center", va="center", transform=ax.transAxes, fontsize=9)
        return
    failing = [e for e in entries if e[4] is False] or list(entries)
    failing.sort(key=lambda e: 0 if e[0] == "V_f" else 1)
    label, v, cfg, rec, passed, why = failing[0]
    r = ok_record(rec)
    if r is None:
        ax.set_title(s, fontsize=10)
        ax.text(0.5, 0.5, "run missing or failed", ha="center", va="center", transform=ax.transAxes)
        return
    i, name = _coordinate(r.result.get("dof_names", []), r)
    good = next((ok_record(e[3]) for e in by_n.get(limit, []) if e[0] == label), None)
    curves = [(good, "0.45", 1.0, f"N = {limit} (passes)", "--")] if good is not None else []
    curves.append((r, "C3", 0.9, f"N = {below} (fails)", "-"))
    t0 = None
    for rec_, color, lw, lab, ls in curves:
        a = rec_.arrays()
        t, y = a["t"] / period, a["q"][:, i]
        if envelope:
            spp = (len(t) - 1) / max(t[-1], 1e-300)
            t, y = _envelope(t, y, spp)
            ax.semilogy(t, np.maximum(y, 1e-300), lw=lw, color=color, ls=ls, label=lab)
            if rec_ is r:
                t0 = (t, y)
        else:
            ax.plot(t, y, lw=lw, color=color, ls=ls, label=lab)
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
    stab = ss.stability()[0] if hasattr(ss, "stability") else None
    ax.set_title(f"{s}: N = {below} at {label}: {short}"
                 + (f" (stability limit {stab})" if stab is not None else ""), fontsize=9)
    ax.set_ylabel(f"|{name}| envelope" + (" (rad)" if name == "α" else "") if envelope else _unit(name))
    ax.legend(fontsize=7, loc="best")


def _has_failing_run(ss) -> bool:
    by_n = {n: entries for n, entries, _ in ss.trail}
    below = ss.accuracy()[1]
    return below is not None and bool(by_n.get(below))


def _no_curve(ss) -> str:
    return f"stable at every N tried, from N = {ss.scan.grid[0]}" if ss.status == "done" else f"no limit: {ss.status}"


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


def draw_figures(data: SweepData, t: dict, out: Path) -> list[Path]:
    """Draw the figures the plan's tables call for under ``out``; ``t``: :func:`~benchsuite.report.tables.all_tables`."""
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
        # Figs. 3-6: one scheme, several N, the pitch (or a modal structure's first mode) against time
        fig, axes = _grid(len(schemes))
        drawn: set[str] = set()
        for ax, s in zip(axes, schemes):
            finest = ok_record(an.flutter.get((s, ns[-1]), (None, None))[1])
            ymax = None
            if finest is not None:
                a = finest.arrays()
                ymax = 3.0 * float(np.max(np.abs(a["q"][:, _coordinate(finest.result.get("dof_names", []))[0]])))
            for n in _pick_ns(ns):
                rec = ok_record(an.flutter.get((s, n), (None, None))[1])
                if rec is None:
                    continue
                a = rec.arrays()
                i, name = _coordinate(rec.result.get("dof_names", []))
                drawn.add(name)
                first = rec.result["runs"][0]
                ax.plot(a["t"] / period, a["q"][:, i], lw=0.9,
                        label=f"N={n}" + (" (diverged)" if first["status"] != "ok" else ""))
            if ymax and math.isfinite(ymax) and ymax > 0:
                ax.set_ylim(-ymax, ymax)
            ax.set_title(s, fontsize=10)
            ax.set_ylabel(_unit(", ".join(sorted(drawn)) or "α"))
            ax.grid(alpha=0.3)
            if ax.lines:
                ax.legend(fontsize=7, loc="upper left")
            else:                            # no flutter point stored for this scheme (missing, unstable)
                ax.text(0.5, 0.5, "no flutter point stored", transform=ax.transAxes, ha="center", fontsize=8)
        for ax in axes[-2:]:
            ax.set_xlabel("t / T_f (flutter periods)")
        what = ", ".join(sorted(drawn)) or "α"
        fig.suptitle(f"{case} · {solver}: {'pitch' if what == 'α' else what} at V* = {an.vstar0:.5g}, several N",
                     fontsize=11)
        files.append(_savefig(fig, out / "responses.png"))
        plt.close(fig)

        # error against N: against the solver's own converged value where the reference is another solver's
        series = {s: [(r["n_per_period"], abs(r[err])) for r in t["convergence"]
                      if r["scheme"] == s and r.get(err) is not None and r[err] != 0]
                  for s in schemes}
        files.append(_loglog_errors(plt, series, plan["search"]["xtol"], "N (steps per flutter period)",
                                    f"|V*_f / {against} - 1|", f"{case} · {solver}: convergence of the flutter speed",
                                    out / "convergence.png",
                                    t["own_uncertainty"] if err == "error_vs_converged" else None, xticks=list(ns)))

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
        # a scheme with no failing N has no curve to show: it is named under the figure, not given an empty panel
        shown = {s: ss for s, ss in an.stability.items() if _has_failing_run(ss)}
        quiet = [f"{s} ({_no_curve(ss)})" for s, ss in an.stability.items() if s not in shown]
        for name, envelope in (("unstable.png", False), ("unstable_envelope.png", True)):
            fig, axes = _grid(max(len(shown), 1))
            for ax, (s, ss) in zip(axes, shown.items()):
                _stability_panel(ax, s, ss, period, envelope)
            if not shown:
                axes[0].axis("off")
            for ax in axes[-2:]:
                ax.set_xlabel("t / T_f (flutter periods)")
            names = {_coordinate(ok_record(e[3]).result.get("dof_names", []))[1]
                     for ss in shown.values() for _, entries, _ in ss.trail for e in entries if ok_record(e[3])}
            coord = "pitch" if names <= {"α"} else "the coordinate that grows"
            what = f"{coord} envelope (max |·| over half a period)" if envelope else coord
            fig.suptitle(f"{case} · {solver}: {what} at the N just below each scheme's accuracy limit", fontsize=11)
            if quiet:
                fig.supxlabel("no failing N to show: " + "; ".join(quiet), fontsize=8, wrap=True)
            files.append(_savefig(fig, out / name))
            plt.close(fig)
    return files
