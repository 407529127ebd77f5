"""The ``euler3d-schemes`` study: several coupling schemes, each at its own N, at one V* (the paper's Fig. 10).

Zhang, Jiang & Ye (2007), Fig. 10, show the AGARD wing's response at M 0.901 and V* = 0.398 (their
flutter point) computed by CA-R-K at N = 1040 steps a flutter period, IA-R-K at 35, second-order EALM
at 83, HLM2 at 35, fourth-order EALM at 104 and HLM4 at 52, as the evidence that IA-R-K and HLM reach
with few steps what the others need many for.  This study runs the same list (the option ``runs``,
``scheme:N`` pairs) and a reference run (``reference``, by default HLM4 at N = 208: four times the
paper's HLM4 steps, so that the flow solver's own BDF error, which every run carries, is small in it
too), each one coupled simulation stored as a unit of kind ``response-3d`` with the configuration of
:func:`~benchsuite_plugins.flow.euler3d.studies.responses.response_unit_config` (a run the
``euler3d-responses`` study made at the same scheme, V*, N and length is reused, and the other way
round).

For each run, from its stored histories: the flutter branch's growth rate and frequency (as
``euler3d-responses`` identifies them) and their differences from the reference's; the response's
deviation from the reference, the largest difference of the four coordinates over the common span,
each coordinate weighed by the square root of its generalised stiffness (the reference interpolated
onto the run's instants by a cubic spline), relative to the reference's largest weighed amplitude;
the samples a period of the highest structural mode, ``N omega_f / omega_max`` (the paper's Fig. 11
finds instability where these are fewest); where the run grows faster than the reference, the
frequency of its fastest-growing mode and the in-vacuo mode nearest it (a parasitic mode turns far
from the flutter frequency); and the cost (steps, fluid solves, pseudo-iterations, wall time).
Writes ``schemes.md``, ``schemes.csv`` and ``schemes.png`` (q1 and q2 of every run against time).
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from benchsuite.api import Setting
from benchsuite.errors import SettingsError
from benchsuite.study import Study, StudyContext, names

__all__ = ["STUDY", "deviation", "parse_runs", "run", "samples_of_the_highest_mode"]

FIGURE = "schemes.png"
PAPER_RUNS = "ca-rk:1040,ia-rk:35,ealm2:83,hlm2:35,ealm4:104,hlm4:52"
GROWS = 1e-3  # a run "grows faster" than the reference when its fastest mode's rate exceeds the reference's by this


def parse_runs(text: str, option: str = "runs") -> list[tuple[str, int]]:
    """``"ca-rk:1040,hlm4:52"`` as ``[("ca-rk", 1040), ("hlm4", 52)]`` (each scheme known, N >= its minimum)."""
    from benchsuite.plugins import default_registry

    registry, out = default_registry(), []
    for item in names(text, option):
        scheme, _, n = item.partition(":")
        try:
            n_per_period = int(n)
        except ValueError:
            raise SettingsError(f"option {option!r}: expected scheme:N pairs, got {item!r}") from None
        cls = registry.scheme(scheme.strip())
        if n_per_period < cls.min_steps_per_period:
            raise SettingsError(f"option {option!r}: N = {n_per_period} is below {scheme}'s minimum of "
                                f"{cls.min_steps_per_period} steps a period")
        out.append((scheme.strip(), n_per_period))
    return out


def samples_of_the_highest_mode(n_per_period: int, flutter_frequency: float, natural: list[float]) -> float:
    """Steps a period of the highest structural mode when a flutter period has ``n_per_period``."""
    return n_per_period * flutter_frequency / max(natural)


def deviation(run: dict, ref: dict, weights) -> float:
    """The largest weighed difference of the run's coordinates from the reference's over their common
    span, relative to the reference's largest weighed amplitude there (module notes)."""
    from scipy.interpolate import CubicSpline

    t, q = np.asarray(run["t"]), np.asarray(run["q"])
    tr, qr = np.asarray(ref["t"]), np.asarray(ref["q"])
    w = np.ones(len(q)) if weights is None else np.asarray(weights, float)
    end = min(t[-1], tr[-1])
    keep = t <= end * (1 + 1e-12)
    on_run = CubicSpline(tr, qr, axis=1)(t[keep])
    scale = float(np.max(np.abs(w[:, None] * qr[:, tr <= end * (1 + 1e-12)])))
    return float(np.max(np.abs(w[:, None] * (q[:, keep] - on_run))) / scale)


def run(ctx: StudyContext) -> dict:
    """The runs, their comparison with the reference, the table and the figure."""
    from benchsuite.simulate import channel_weights, make_solver, resolve_case
    from benchsuite.structure import structure_from_case
    from benchsuite_plugins.flow.euler3d.studies.responses import (identify, natural_frequencies,
                                                                   response_run, response_unit_config, stored_response)

    o = ctx.options
    case = resolve_case(o["case"])
    vstar, periods = float(o["vstar"]), float(o["periods"])
    runs_asked = parse_runs(o["runs"])
    (ref_scheme, ref_n), = parse_runs(o["reference"], "reference")
    flows: list = []

    def one(scheme: str, n: int) -> dict:
        cfg = response_unit_config(case, scheme, vstar, n, periods)

        def compute(checkpoint) -> dict:
            if not flows:
                flows.append(make_solver(case, "euler3d"))
            return response_run(case, flows[0], scheme, vstar, n, periods, checkpoint=checkpoint)

        rec = stored_response(ctx, cfg, compute)
        ctx.progress(f"{scheme} N = {n}: {rec['status']}, {rec['steps']} steps, {rec['wall_time_s']:.0f} s"
                     f"{' (stored)' if rec['reused'] else ''}")
        return dict(rec, scheme=scheme, n_per_period=n)

    weights = channel_weights(structure_from_case(case))
    ref = one(ref_scheme, ref_n)
    runs = [one(s, n) for s, n in runs_asked]
    ref, runs = dict(ref, **identify(ref, case, weights)), [dict(r, **identify(r, case, weights)) for r in runs]
    natural = natural_frequencies(case.structure)
    rows = [_row(r, ref, weights, case.flutter_frequency, natural) for r in runs]
    ref_row = _row(ref, ref, weights, case.flutter_frequency, natural)
    _figure(ctx, case, ref, runs, vstar)
    ctx.write_text("schemes.csv", _csv([dict(ref_row, role="reference"), *(dict(r, role="run") for r in rows)]))
    ctx.write_text("schemes.md", "\n".join(_markdown(ctx, case, vstar, periods, ref_row, rows, natural)))
    return dict(case=case.name, vstar=vstar, periods=periods, reference=ref_row, runs=rows,
                command=ctx.command, commit=ctx.commit)


def _row(r: dict, ref: dict, weights, flutter_frequency: float, natural: list[float]) -> dict:
    b, rb = r["branch"] or {}, ref["branch"] or {}
    growing = None
    if r["status"] != "ok" or r["growth_rate"] > ref["growth_rate"] + GROWS:
        w = r["frequency"]
        nearest = int(np.argmin([abs(math.log(max(w, 1e-9) / x)) for x in natural])) + 1
        growing = dict(frequency=w, growth_rate=r["growth_rate"], nearest_mode=nearest,
                       parasitic=not 0.5 * flutter_frequency <= w <= 2.0 * flutter_frequency)
    return dict(scheme=r["scheme"], n_per_period=r["n_per_period"], status=r["status"],
                samples_highest_mode=samples_of_the_highest_mode(r["n_per_period"], flutter_frequency, natural),
                branch_growth=b.get("growth_rate", math.nan), branch_frequency=b.get("frequency", math.nan),
                growth_difference=b.get("growth_rate", math.nan) - rb.get("growth_rate", math.nan),
                frequency_difference=b.get("frequency", math.nan) - rb.get("frequency", math.nan),
                deviation=deviation(r, ref, weights), growing=growing, steps=r["steps"],
                fluid_solves=r["fluid_solves"], pseudo_iterations=r["pseudo_iterations"],
                wall_time_s=r["wall_time_s"], mesh=r["mesh"])


def _csv(rows: list[dict]) -> str:
    keys = [k for k in rows[0] if k != "growing"] + ["growing_frequency", "growing_nearest_mode", "growing_parasitic"]
    buf = io.StringIO()
    out = csv.DictWriter(buf, keys, lineterminator="\n")
    out.writeheader()
    for r in rows:
        g = r["growing"] or {}
        out.writerow({**{k: r[k] for k in keys[:-3]}, "growing_frequency": g.get("frequency", ""),
                      "growing_nearest_mode": g.get("nearest_mode", ""), "growing_parasitic": g.get("parasitic", "")})
    return buf.getvalue()


def _markdown(ctx, case, vstar, periods, ref, rows, natural) -> list[str]:
    md = [*ctx.header(f"{case.name} on `euler3d`: the schemes at their own N at V* = {vstar:g} (the paper's Fig. 10)"),
          f"- Case: M {case.mach:g}, mu {case.structure['mu']:g}; V* = {vstar:g}; {periods:g} reference flutter periods "
          f"a run (omega_f / omega_alpha = {case.flutter_frequency:g}); mesh {ref['mesh']}; each run a unit under "
          "`units/response-3d/`",
          f"- Reference: {ref['scheme']} at N = {ref['n_per_period']}: flutter branch growth "
          f"{ref['branch_growth']:+.4e}, omega {ref['branch_frequency']:.4f} ({ref['status']})", "",
          "Growth rates and frequencies per unit tau = omega_alpha t (the flutter branch, as `euler3d-responses` "
          "identifies it); *deviation*: the largest difference of the stiffness-weighed coordinates from the "
          "reference's over the common span, relative to the reference's largest; *highest-mode samples*: steps a "
          f"period of the highest structural mode (omega {max(natural):.4f}), N omega_f / omega_max; *grows at*: "
          "where the run grows faster than the reference (or diverged), the frequency of its fastest mode and the "
          "in-vacuo mode nearest it.", "",
          "| scheme | N | highest-mode samples | status | branch growth | minus reference | branch omega | minus reference "
          "| deviation | grows at | steps | fluid solves | pseudo-iterations | wall time (s) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        g = r["growing"]
        grows = "—" if g is None else (f"omega {g['frequency']:.3f} (nearest mode {g['nearest_mode']}; "
                                       + ("parasitic" if g["parasitic"] else "the flutter band") + ")")
        md.append(f"| {r['scheme']} | {r['n_per_period']} | {r['samples_highest_mode']:.1f} | {r['status']} | "
                  f"{r['branch_growth']:+.3e} | {r['growth_difference']:+.2e} | {r['branch_frequency']:.4f} | "
                  f"{r['frequency_difference']:+.2e} | {r['deviation']:.2e} | {grows} | {r['steps']} | "
                  f"{r['fluid_solves']} | {r['pseudo_iterations']} | {r['wall_time_s']:.0f} |")
    md += ["", "The paper (Zhang, Jiang & Ye 2007, Fig. 10, M 0.901, V* = 0.398) draws these schemes' responses on "
           "one another: CA-R-K needs N = 1040 for what IA-R-K and HLM2 give at 35 and HLM4 at 52, the explicit "
           "Adams schemes 83 (second order) and 104 (fourth). Its coupling step 0.002 s is N = 26 a flutter period, "
           "10 a period of the first torsion mode.", "", f"![responses]({FIGURE})", ""]
    return md


def _figure(ctx, case, ref, runs, vstar) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    T = 2.0 * math.pi / case.flutter_frequency
    for r, style in [(ref, dict(c="k", lw=2.0, alpha=0.5)), *((r, dict(lw=0.9)) for r in runs)]:
        b = r["branch"] or {}
        label = (f"{r['scheme']} N={r['n_per_period']}" + (" (reference)" if r is ref else "")
                 + (f": {b['growth_rate']:+.2e}, omega {b['frequency']:.3f}" if b else ""))
        for i, ax in enumerate(axes):
            ax.plot(np.asarray(r["t"]) / T, r["q"][i], label=label if i == 0 else None, **style)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"q{i + 1}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    axes[-1].set_xlabel("t / T_f (reference flutter periods)")
    ctx.save_figure(fig, FIGURE, f"{case.name}: euler3d, schemes at their own N, V* = {vstar:g}, M = {case.mach:g}",
                    dpi=110)


STUDY = Study(
    name="euler3d-schemes", description="the paper's Fig. 10 on euler3d: several schemes at their own N at one V*",
    run=run, out="agard445.6/euler3d", solver="euler3d",
    cost="hours on the coarse mesh (CA-R-K at N = 1040 is some 8,000 steps; the reference 1,700)",
    options={"case": Setting("agard445.6", "case name or TOML path"),
             "vstar": Setting(0.398, "flutter speed index (the paper's Fig. 10: its flutter point)"),
             "runs": Setting(PAPER_RUNS, "comma-separated scheme:N pairs (the paper's Fig. 10)"),
             "reference": Setting("hlm4:208", "scheme:N of the reference run"),
             "periods": Setting(8.0, "reference flutter periods a run")})
