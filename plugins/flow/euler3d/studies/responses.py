"""The ``euler3d-responses`` study: the wing's four generalised coordinates below, near and above flutter.

One coupled simulation (:func:`benchsuite.simulate.simulate`) per flutter speed index, each a stored
unit (kind ``response-3d``: the run's status, its cost and its four modal histories, a few hundred
samples each), so that processes started with one ``vstars`` each fill the same store and a
last call with all of them only draws.  Writes ``responses_vs_vstar.png`` (q1-q4 against time of the runs
of ``vstars``, the identified growth rate and frequency on each panel's legend), ``fig9.png`` (the
paper's Fig. 9: one column per run ``near`` flutter, at the fractions ``near`` of ``vf``, by default
0.98, 1.00 and 1.02 times the M 0.901 root the boundary study found, each column's q1-q4 with its
identified growth rate and frequency above it), ``modes.png`` (which mode
flutters: the frequency and growth rate of every significant identified mode against V*, beside the
structure's natural frequencies), ``responses.md`` and ``responses.json``.

Two identifications are made for each run when the report is written, from its stored histories
(so that the analysis may change without a run being redone), every coordinate weighed by the
square root of its generalised stiffness (:func:`benchsuite.simulate.channel_weights`): the
framework's (:meth:`Response.identify`, the fastest-growing significant mode over the run's last
half, as the flutter search sees it) and the flutter branch's: the mode of the whole run's matrix
pencil with the largest envelope over the run among those within 0.5-2 times the case's reference
flutter frequency.  Where two
runs' branches bracket zero growth, the report interpolates a flutter speed index between them
linearly: an estimate from the responses, not the flutter search of ``benchsuite flutter``.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from benchsuite.api import Setting
from benchsuite.errors import SettingsError
from benchsuite.study import Study, StudyContext, floats

__all__ = ["STUDY", "coalescence", "flutter_branch", "identify", "natural_frequencies", "near_vstars", "response_run", "response_unit_config", "stored_response", "run",
           "significant_modes"]

FIGURE = "responses_vs_vstar.png"  # not responses.png: a sweep of this case and solver writes its own there
MODES_FIGURE = "modes.png"
FIG9 = "fig9.png"
#: V*_f of the near-flutter runs by default: the M 0.901 root on the coarse mesh, HLM4, N = 50, 8 periods
#: (``reports/agard445.6/euler3d/boundary/boundary.md``, 0.384573 to xtol 1e-3), to four digits
VF_COARSE = 0.3846
VERSION = "euler3d-response-1"
SIGNIFICANT = 0.01  # a mode is drawn when its amplitude is this share of its run's largest oscillating mode


def response_unit_config(case, scheme: str, vstar: float, n_per_period: int, periods: float) -> dict:
    """What one run depends on: the case's structure and flow, the scheme, V*, N, its length and
    every solver setting."""
    from benchsuite.api import keyed_settings
    from benchsuite_plugins.flow.euler3d.solver import SCHEME_VERSION, Euler3D

    settings = keyed_settings("euler3d", Euler3D.settings_spec, case.solver_settings.get("euler3d", {}))
    return dict(case=case.name, structure=dict(case.structure), mach=float(case.mach),
                flutter_frequency=float(case.flutter_frequency), perturbation=dict(case.perturbation),
                scheme=scheme, vstar=float(vstar), n_per_period=int(n_per_period), periods=float(periods),
                settings=settings, version=f"{SCHEME_VERSION}/{VERSION}")


def flutter_branch(modes: list[dict], frequency: float, span: float) -> dict | None:
    """The mode of largest envelope over a window of length ``span``, ``a max(1, e^(sigma span))``
    (:func:`benchsuite.analysis.growth_rate`'s measure: a growing mode counts by its end), within
    0.5-2 times ``frequency`` (``None`` if there is none)."""
    near = [m for m in modes if 0.5 * frequency <= m["frequency"] <= 2.0 * frequency]
    envelope = lambda m: m["amplitude"] * math.exp(max(0.0, min(m["growth_rate"] * span, 700.0)))  # noqa: E731
    return max(near, key=envelope) if near else None


#: The most samples a stored history keeps: a run of more steps keeps every k-th, counted back from
#: its last (evenly spaced, as the identification needs), so that a unit stays small (CA-R-K at
#: N = 1040 over 8 periods is 8,320 steps; every 4th is still 260 samples a flutter period and 43 a
#: period of the highest mode).
MAX_SAMPLES = 2400


def history_stride(steps: int) -> int:
    """Every how many steps a history of ``steps`` steps is kept (:data:`MAX_SAMPLES`)."""
    return max(1, math.ceil(steps / MAX_SAMPLES))


def response_run(case, flow, scheme, v, n_per_period, periods, checkpoint=None) -> dict:
    """One run: its status, cost (wall and CPU time, the flow solver's threads) and four modal
    histories, every :func:`history_stride`-th step back from the last (the identification is the report's).
    A long run notes its progress every two minutes (:func:`benchsuite.progress.step_notes`) and,
    given a ``checkpoint`` (:func:`stored_response`), saves its state every ten minutes to the cache, so
    that a run stopped part way goes on from there when the study is run again (:mod:`benchsuite.resume`)."""
    from benchsuite.progress import step_notes
    from benchsuite.simulate import simulate

    t0, c0 = time.perf_counter(), time.process_time()
    r = simulate(case, flow, scheme, vstar=v, n_per_period=n_per_period, periods=periods,
                 on_step=step_notes(f"{scheme} N = {n_per_period} at V* = {v:g}"),
                 checkpoint=checkpoint)
    earlier = r.extra.get("earlier_cpu_s", 0.0)
    steps = len(r.t) - 1
    every = history_stride(steps)
    keep = np.arange(steps % every, steps + 1, every)      # evenly spaced, ending on the last step
    return dict(vstar=float(v), status=r.status, reason=r.reason, steps=steps,
                fluid_solves=int(r.fluid_solves), pseudo_iterations=int(r.pseudo_iterations),
                wall_time_s=time.perf_counter() - t0 + r.extra.get("earlier_wall_s", 0.0),
                cpu_time_s=time.process_time() - c0 + earlier, threads=int(r.threads),
                mesh=flow.settings["mesh"], history_every=every, t=[float(x) for x in r.t[keep]],
                q=[[float(x) for x in row] for row in r.q[keep].T])


def stored_response(ctx, cfg: dict, run) -> dict:
    """The study's stored ``response-3d`` unit ``cfg``, computed by ``run(checkpoint)`` where absent:
    resumable from the cache until its result is stored."""
    from benchsuite.resume import until_stored

    with until_stored("response-3d", cfg, fresh=ctx.force) as checkpoint:
        return ctx.unit("response-3d", cfg, lambda: run(checkpoint))


def identify(rec: dict, case, weights) -> dict:
    """The two identifications of a stored run (module notes): the framework's over the last half
    (at most 10 reference periods, as :meth:`~benchsuite.simulate.Response.identify`) and the whole
    run's modes with the flutter branch among them, every coordinate weighed by ``weights``."""
    from benchsuite.analysis import growth_rate

    t, q = np.asarray(rec["t"]), np.asarray(rec["q"]).T
    T = 2.0 * math.pi / case.flutter_frequency
    last = max(min(0.5 * (t[-1] - t[0]) / T, 10.0), 1.0)
    framework = growth_rate(t, q, last_periods=last, period=T, weights=weights)
    whole = growth_rate(t, q, weights=weights)
    modes = [dict(growth_rate=float(m.growth_rate), frequency=float(m.frequency), amplitude=float(m.amplitude))
             for m in whole.modes]
    return dict(growth_rate=float(framework.growth_rate), frequency=float(framework.frequency), modes=modes,
                branch=flutter_branch(modes, case.flutter_frequency, float(t[-1] - t[0])))


def significant_modes(rec: dict) -> list[dict]:
    """The oscillating modes of a run's whole-run identification whose amplitude is at least
    ``SIGNIFICANT`` of the largest one's, by frequency."""
    osc = [m for m in rec["modes"] if m["frequency"] > 1e-6]
    top = max((m["amplitude"] for m in osc), default=0.0)
    return sorted((m for m in osc if m["amplitude"] >= SIGNIFICANT * top), key=lambda m: m["frequency"])


def natural_frequencies(structure: dict) -> list[float]:
    """The structure's in-vacuo frequencies per unit structural time (units of omega_ref), ascending:
    the framework's own (:meth:`benchsuite.structure.Structure.natural_frequencies`)."""
    from benchsuite.structure import structure_from_config

    return [float(w) for w in structure_from_config("case", structure).natural_frequencies()]


def coalescence(runs: list[dict]) -> list[dict]:
    """Per run with a flutter branch: the branch, the dominant mode above it (of the significant modes
    above its frequency, the one of largest amplitude: the branch it approaches), and their gap."""
    out = []
    for r in runs:
        b = r["branch"]
        if not b:
            continue
        above = [m for m in significant_modes(r) if m["frequency"] > b["frequency"] * (1 + 1e-9)]
        nxt = max(above, key=lambda m: m["amplitude"]) if above else None
        out.append(dict(vstar=r["vstar"], branch=b, next=nxt,
                        gap=None if nxt is None else nxt["frequency"] - b["frequency"]))
    return out


def _estimate(runs: list[dict]) -> tuple[float, float] | None:
    """V* where the flutter branch's growth rate crosses zero between neighbouring runs, and the
    branch's frequency there, both interpolated linearly (``None`` without a bracket)."""
    pts = sorted((r["vstar"], r["branch"]["growth_rate"], r["branch"]["frequency"]) for r in runs if r["branch"])
    for (v0, g0, w0), (v1, g1, w1) in zip(pts, pts[1:]):
        if g0 < 0.0 <= g1:
            s = -g0 / (g1 - g0)
            return v0 + s * (v1 - v0), w0 + s * (w1 - w0)
    return None


def run(ctx: StudyContext) -> dict:
    """The responses figure, its table and summary."""
    from benchsuite.simulate import channel_weights, make_solver, resolve_case
    from benchsuite.structure import structure_from_case
    from benchsuite_plugins.flow.euler3d.scaling import WingScaling

    o = ctx.options
    case = resolve_case(o["case"])
    scheme, n_per_period, periods = o["scheme"], int(o["n_per_period"]), float(o["periods"])
    flows: list = []

    def response(v: float, checkpoint) -> dict:
        if not flows:
            flows.append(make_solver(case, "euler3d"))
        return response_run(case, flows[0], scheme, v, n_per_period, periods, checkpoint=checkpoint)

    wide = floats(o["vstars"], "vstars")
    near = near_vstars(o["near"], float(o["vf"]))
    runs = []
    for v in wide + [v for _, v in near if v not in wide]:
        cfg = response_unit_config(case, scheme, v, n_per_period, periods)
        rec = stored_response(ctx, cfg, lambda checkpoint, v=v: response(v, checkpoint))
        runs.append(rec)
        ctx.progress(f"V* = {v:g}: {rec['status']}, {rec['steps']} steps, {rec['wall_time_s']:.0f} s"
                     f"{' (stored)' if rec['reused'] else ''}")
    runs.sort(key=lambda r: r["vstar"])
    weights = channel_weights(structure_from_case(case))
    runs = [dict(r, **identify(r, case, weights)) for r in runs]
    est = _estimate(runs)
    _figure(ctx, case, [r for r in runs if r["vstar"] in wide], scheme, n_per_period)
    if near:
        _fig9(ctx, case, [(f, next(r for r in runs if r["vstar"] == v)) for f, v in near], float(o["vf"]), scheme,
              n_per_period)
    natural = natural_frequencies(case.structure)
    _modes_figure(ctx, case, runs, natural)
    published = {round(p["mach"], 3): p for p in case.published.get("flutter_points", [])}.get(round(case.mach, 3))
    scaling = WingScaling.from_structure(structure_from_case(case),
                                         case.solver_settings.get("euler3d", {}).get("density_basis", "equivalent"))
    md = [*ctx.header(f"{case.name} on `euler3d`: responses below, near and above flutter"),
          f"- Case: M {case.mach:g}, mu {case.structure['mu']:g}; scheme {scheme}, N = {n_per_period} steps a "
          f"reference flutter period (omega_f / omega_alpha = {case.flutter_frequency:g}), {periods:g} periods; "
          f"mesh {runs[0]['mesh'] if runs else '?'}; each run a unit under `units/response-3d/`", "",
          "Growth rates and frequencies per unit structural time tau = omega_alpha t, identified from the stored "
          "histories by the matrix pencil with each coordinate weighed by the square root of its generalised "
          "stiffness (the strain energy's norm). *Framework*: the fastest-growing significant mode of the run's "
          "last half (what the flutter search sees; for a run that diverged that half ends in the breakdown, and small "
          "fits of its last steps can pass for the fastest mode). *Flutter branch*: of the whole run's modes, the one "
          "of largest envelope over the run, a max(1, e^(sigma T)), within 0.5-2 times the reference flutter "
          "frequency.", "",
          "| V* | status | framework growth | framework omega | branch growth | branch omega | steps | fluid solves "
          "| pseudo-iterations | wall time (s) |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        b = r["branch"] or {}
        md.append(f"| {r['vstar']:.4g} | {r['status']} | {r['growth_rate']:+.3e} | {r['frequency']:.4f} | "
                  f"{b.get('growth_rate', math.nan):+.3e} | {b.get('frequency', math.nan):.4f} | {r['steps']} | "
                  f"{r['fluid_solves']} | {r['pseudo_iterations']} | {r['wall_time_s']:.0f} |")
    md.append("")
    if near:
        md += [f"The paper's Fig. 9 (its V* 0.389, 0.398 and 0.406: 0.98, 1.00 and 1.02 of its V*_f 0.398), here at "
               + ", ".join(f"{f:g}" for f, _ in near) + f" of V*_f = {float(o['vf']):g}, this solver's root "
               "(`fig9.png`; q1-q4 of each run, its flutter branch's growth rate and frequency above it):", "",
               f"![Fig. 9]({FIG9})", ""]
    md += [f"V* = {r['vstar']:.4g} stopped early: {r['reason']} (a response above flutter grows until the "
           f"harness or the flow stops it; its history up to there is the result)." for r in runs if r["status"] != "ok"]
    if any(r["status"] != "ok" for r in runs):
        md.append("")
    if est:
        dim = scaling.dimensional_flutter(est[0], est[1], float(case.structure["mu"]))
        md.append(f"Estimate from the responses (linear between the bracketing runs, not a flutter search): "
                  f"V*_f = {est[0]:.4f}, omega_f / omega_alpha = {est[1]:.4f}; U_f = {dim['speed_m_s']:.1f} m/s, "
                  f"f_f = {dim['frequency_hz']:.2f} Hz.")
    else:
        md.append("No two runs' flutter branches bracket zero growth: no flutter speed is estimated.")
    md += _modes_section(runs, natural)
    if published:
        md.append(f"The experiment (Yates 1987) at this Mach number: V*_f = {published['flutter_speed_index']}, "
                  f"omega_f / omega_alpha = {published['frequency_ratio']}; the paper's Euler solver: 0.398 and 0.3912.")
    md.append("")
    ctx.write_text("responses.md", "\n".join(md))
    keep = ("vstar", "status", "reason", "growth_rate", "frequency", "branch", "modes", "steps", "fluid_solves",
            "pseudo_iterations", "wall_time_s", "mesh")
    summary = dict(case=case.name, solver="euler3d", scheme=scheme, n_per_period=n_per_period, periods=periods,
                   command=ctx.command, commit=ctx.commit, runs=[{k: r[k] for k in keep} for r in runs],
                   estimate=None if est is None else dict(vstar=est[0], frequency=est[1]))
    ctx.write_text("responses.json", json.dumps(summary, indent=1))
    return {k: v for k, v in summary.items() if k != "runs"}


def _figure(ctx, case, runs, scheme, n_per_period) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    T = 2.0 * math.pi / case.flutter_frequency
    for r in runs:
        t = np.asarray(r["t"]) / T
        b = r["branch"]
        label = (f"V* = {r['vstar']:.4g}: " + (f"branch growth {b['growth_rate']:+.2e}, omega {b['frequency']:.3f}"
                                               if b else "no flutter branch"))
        for i, ax in enumerate(axes):
            ax.plot(t, r["q"][i], lw=0.9, label=label if i == 0 else None)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"q{i + 1}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t / T_f (reference flutter periods)")
    mesh = runs[0]["mesh"] if runs else "?"
    ctx.save_figure(fig, FIGURE, f"{case.name}: euler3d ({mesh} mesh), {scheme}, N = {n_per_period}, M = {case.mach:g}",
                    dpi=110)


def near_vstars(text: str, vf: float) -> list[tuple[float, float]]:
    """``(fraction, V*)`` of the near-flutter runs: each fraction of ``text`` (comma-separated; '' for
    none) times ``vf``, V* to four digits (so that a run's key does not hang on the last bit)."""
    if not str(text).strip():
        return []
    if not vf > 0:
        raise SettingsError(f"option 'vf': a positive flutter speed index, got {vf!r}")
    return [(f, round(f * vf, 4)) for f in floats(text, "near")]


def _fig9(ctx, case, near: list[tuple[float, dict]], vf: float, scheme, n_per_period) -> None:
    """One column per near-flutter run, q1-q4 against time, its branch's growth rate and frequency on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, len(near), figsize=(4.2 * len(near), 9), sharex=True, squeeze=False)
    T = 2.0 * math.pi / case.flutter_frequency
    for c, (f, r) in enumerate(near):
        t = np.asarray(r["t"]) / T
        b = r["branch"]
        axes[0, c].set_title(f"V* = {r['vstar']:.4g} ({f:g} V*_f)\n" + (
            f"growth {b['growth_rate']:+.2e}, omega {b['frequency']:.4f}" if b else "no flutter branch"), fontsize=9)
        for i in range(4):
            axes[i, c].plot(t, r["q"][i], lw=0.9, c=f"C{i}")
            axes[i, c].grid(alpha=0.3)
            if c == 0:
                axes[i, c].set_ylabel(f"q{i + 1}")
        axes[-1, c].set_xlabel("t / T_f")
    mesh = near[0][1]["mesh"]
    ctx.save_figure(fig, FIG9, f"{case.name}: euler3d ({mesh} mesh), {scheme}, N = {n_per_period}, M = {case.mach:g}, "
                    f"near V*_f = {vf:g} (the paper's Fig. 9)", dpi=100)


def _modes_section(runs: list[dict], natural: list[float]) -> list[str]:
    """Which mode flutters: the flutter branch against the mode above it, and each run's significant modes."""
    md = ["", f"### Which mode flutters (`{MODES_FIGURE}`)", "",
          "The structure's natural frequencies (in vacuo, per unit tau): "
          + ", ".join(f"mode {i + 1} {w:.4f}" for i, w in enumerate(natural)) + ". Identified modes of each whole run "
          f"with at least {SIGNIFICANT:.0%} of its largest oscillating mode's amplitude, omega (growth rate):", "",
          "| V* | flutter branch | dominant mode above it | gap | significant modes |", "|---|---|---|---|---|"]
    pairs = coalescence(runs)
    for c, r in zip(pairs, [r for r in runs if r["branch"]]):
        b, n = c["branch"], c["next"]
        md.append(f"| {c['vstar']:.4g} | {b['frequency']:.4f} ({b['growth_rate']:+.2e}) | "
                  + (f"{n['frequency']:.4f} ({n['growth_rate']:+.2e})" if n else "—") + " | "
                  + (f"{c['gap']:.4f}" if c["gap"] is not None else "—") + " | "
                  + "; ".join(f"{m['frequency']:.3f} ({m['growth_rate']:+.3f})" for m in significant_modes(r)) + " |")
    if pairs and pairs[0]["next"]:
        near = lambda w: int(np.argmin([abs(math.log(w / x)) for x in natural])) + 1  # noqa: E731
        gaps = [c["gap"] for c in pairs if c["gap"] is not None]
        md += ["", f"At the lowest V* the flutter branch lies nearest mode {near(pairs[0]['branch']['frequency'])}'s "
               f"natural frequency and the dominant mode above it nearest mode {near(pairs[0]['next']['frequency'])}'s; "
               f"from V* {pairs[0]['vstar']:g} to {pairs[-1]['vstar']:g} their gap goes "
               + " -> ".join(f"{g:.3f}" for g in gaps) + ", the branch's growth rate "
               + " -> ".join(f"{c['branch']['growth_rate']:+.4f}" for c in pairs) + "."]
    md.append("")
    return md


def _modes_figure(ctx, case, runs, natural) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_w, ax_g) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    for r in runs:
        ms = significant_modes(r)
        top = max((m["amplitude"] for m in ms), default=1.0)
        size = [12 + 60 * (1 + math.log10(max(m["amplitude"] / top, 1e-2)) / 2) for m in ms]
        ax_w.scatter([r["vstar"]] * len(ms), [m["frequency"] for m in ms], s=size, c="tab:blue", alpha=0.6)
        ax_g.scatter([r["vstar"]] * len(ms), [m["growth_rate"] for m in ms], s=size, c="tab:blue", alpha=0.6)
    pairs = coalescence(runs)
    for key, colour, label in (("branch", "tab:red", "flutter branch"), ("next", "tab:green", "dominant mode above it")):
        pts = [(c["vstar"], c[key]) for c in pairs if c[key]]
        if pts:
            ax_w.plot([v for v, _ in pts], [m["frequency"] for _, m in pts], "o-", c=colour, label=label)
            ax_g.plot([v for v, _ in pts], [m["growth_rate"] for _, m in pts], "o-", c=colour, label=label)
    # the structural branches in view: modes 1-3 in frequency; growth rates of the two lines and beyond
    ax_w.set_ylim(0.0, 1.15 * sorted(natural)[min(2, len(natural) - 1)])
    shown = [c[k]["growth_rate"] for c in pairs for k in ("branch", "next") if c[k]]
    ax_g.set_ylim(min([-0.1, *shown]) * 1.5, max([0.02, *shown]) * 1.5)
    for i, w in enumerate(natural):
        ax_w.axhline(w, ls="--", lw=0.8, c="gray")
        ax_w.annotate(f"mode {i + 1} in vacuo", (ax_w.get_xlim()[1], w), fontsize=7, va="bottom", ha="right",
                      color="gray")
    ax_g.axhline(0.0, lw=0.8, c="k")
    ax_w.set_ylabel("omega / omega_alpha")
    ax_g.set_ylabel("growth rate per unit tau")
    ax_g.set_xlabel("V*")
    for ax in (ax_w, ax_g):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ctx.save_figure(fig, MODES_FIGURE, f"{case.name}: identified modes against V* (M = {case.mach:g}); marker size: "
                    "amplitude share; modes off the axes in responses.md", dpi=110)


STUDY = Study(
    name="euler3d-responses", description="the wing's generalised coordinates on euler3d below, near and above flutter",
    run=run, out="agard445.6/euler3d", solver="euler3d", cost="about 20 min a V* on the coarse mesh",
    options={"case": Setting("agard445.6", "case name or TOML path (the report folder stays the study's)"),
             "vstars": Setting("0.30,0.37,0.40,0.45", "comma-separated flutter speed indices (responses_vs_vstar.png)"),
             "vf": Setting(VF_COARSE, "the flutter speed index the near-flutter runs are fractions of (default: "
                                      "the M 0.901 root on the coarse mesh, HLM4, N = 50)"),
             "near": Setting("0.98,1.0,1.02", "fractions of vf for the near-flutter runs of fig9.png ('': none)"),
             "scheme": Setting("hlm4", "coupling scheme"),
             "n_per_period": Setting(50, "steps per reference flutter period"),
             "periods": Setting(8.0, "reference flutter periods a run")})
