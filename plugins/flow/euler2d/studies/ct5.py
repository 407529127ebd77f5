"""The ``euler2d-ct5`` study: the AGARD CT5 pitching loops.

The NACA 0012 pitching about the quarter chord at M 0.755 (:data:`~.pitching.CT5`) on ``euler2d``,
three cycles from the steady state, one stored unit (kind ``forced-pitching``) per run: its first
harmonics beside Theodorsen's incompressible theory scaled by Prandtl-Glauert (for scale, not a
check), the hysteresis loops and time histories, and with ``sensitivity`` the same motion with twice
the steps a cycle and on the next finer mesh.  Writes ``report.md``, ``loops.png`` and ``history.csv``.

No published CT5 numbers are compared: neither Landon's measured first harmonics nor an Euler
computation's are in this repository's sources, and numbers from memory are not a source.  The report
says so.
"""

from __future__ import annotations

import math

import numpy as np

from benchsuite.api import Setting
from benchsuite.study import Study, StudyContext
from benchsuite_plugins.flow.euler2d.studies.pitching import (
    CT5, ForcedPitching, PitchingResult, forced_pitching, pitching_settings, theodorsen_pitching)
from benchsuite_plugins.flow.euler2d.studies.report_helpers import pyplot

__all__ = ["CT5_SETTINGS", "STUDY", "pitching_unit", "run"]

CT5_SETTINGS = dict(pseudo_tol=1e-2, pseudo_max_iter=150)  # the slow test's (the solver defaults since 05e15db, stated)


def pitching_unit(ctx: StudyContext, motion: ForcedPitching, steps_per_cycle: int, cycles: int,
                  settings: dict) -> PitchingResult:
    """One forced pitching run through the study's store (kind ``forced-pitching``)."""
    from benchsuite_plugins.flow.euler2d.solver import SCHEME_VERSION

    config = dict(motion=motion.motion(), steps_per_cycle=int(steps_per_cycle), cycles=int(cycles),
                  settings=pitching_settings(motion, settings), version=SCHEME_VERSION)
    label = f"{config['settings']['mesh']} mesh, {steps_per_cycle} steps a cycle"

    def compute() -> dict:
        return forced_pitching(motion, steps_per_cycle, cycles, settings,
                               progress=lambda c, n: ctx.progress(f"{label}: cycle {c} of {n}")).as_dict()

    rec = ctx.unit("forced-pitching", config, compute)
    if rec["reused"]:
        ctx.progress(f"{label}: stored")
    return PitchingResult.from_dict(motion, rec)


def run(ctx: StudyContext) -> dict:
    """The CT5 report: ``report.md``, ``loops.png`` and ``history.csv``."""
    from benchsuite_plugins.flow.euler2d.mesh import LEVELS

    steps_per_cycle, cycles = ctx.options["steps_per_cycle"], ctx.options["cycles"]
    settings = dict(CT5_SETTINGS)
    r = pitching_unit(ctx, CT5, steps_per_cycle, cycles, settings)
    m = CT5
    lift0, mom0 = theodorsen_pitching(m.k, m.a)
    pg = 1.0 / math.sqrt(1.0 - m.mach**2)
    deg = math.degrees
    lines = ["t,alpha_deg,cl,cm"] + [f"{t:.8g},{deg(a) + m.alpha0_deg:.8g},{cl:.8g},{cm:.8g}"
                                      for t, a, cl, cm in zip(r.t, r.alpha, r.cl, r.cm)]
    ctx.write_text("history.csv", "\n".join(lines) + "\n")
    _loops_figure(ctx, r, lift0 * pg, mom0 * pg)

    periodic = ""
    if r.cl1_previous is not None:
        periodic = (f"Periodicity: from cycle {r.cycles - 1} to {r.cycles} the first harmonics change by "
                    f"{abs(r.cl1) / abs(r.cl1_previous) - 1:+.2%} in |c_l1| "
                    f"({deg(np.angle(r.cl1 / r.cl1_previous)):+.2f} deg) and "
                    f"{abs(r.cm1) / abs(r.cm1_previous) - 1:+.2%} in |c_m1| "
                    f"({deg(np.angle(r.cm1 / r.cm1_previous)):+.2f} deg).")

    checks = []
    if ctx.options["sensitivity"]:
        levels = list(LEVELS)
        base_level = r.settings["mesh"]
        finer = levels[levels.index(base_level) + 1] if levels.index(base_level) + 1 < len(levels) else None
        variants = [(f"{2 * steps_per_cycle} steps a cycle", 2 * steps_per_cycle, settings)]
        if finer is not None:
            variants.append((f"{finer} mesh", steps_per_cycle, dict(settings, mesh=finer)))
        for label, n, st in variants:
            checks.append((label, pitching_unit(ctx, CT5, n, cycles, st)))

    def row(name, Y, unit=1.0):
        return f"| {name} | {abs(Y) / unit:.4g} | {abs(Y) * math.pi / 180 / unit:.4g} | {deg(np.angle(Y)):+.1f} |"

    md = [
        *ctx.header("AGARD CT5: NACA 0012 pitching about the quarter chord, on `euler2d`"),
        f"- Case: {m.source}; M = {m.mach:g}, alpha = {m.alpha0_deg:g} + {m.alpha1_deg:g} sin(omega t) deg, "
        f"k = omega c / 2U = {m.k:g}",
        f"- Run: {r.settings['mesh']} mesh, {r.cycles} cycles from the steady state at alpha0, "
        f"{r.steps_per_cycle} steps a cycle (time order {r.settings['time_order']}), pseudo_tol {r.settings['pseudo_tol']:g}; "
        f"{r.pseudo_per_step:.1f} multigrid cycles a step; {r.wall_time_s:.0f} s",
        "- Each run is a unit under `units/forced-pitching/` (its harmonics and its short time history), reused by "
        "a later run of the study with the same configuration",
        "",
        "First harmonics of the last cycle, per unit pitch amplitude; phase relative to the pitch "
        "(positive leads it). `c_m` is nose-up about the quarter chord.",
        "",
        "| quantity | amplitude /rad | amplitude /deg | phase (deg) |",
        "|---|---|---|---|",
        row("c_l, euler2d", r.cl1),
        row("c_l, Theodorsen (incompressible flat plate)", lift0),
        row("c_l, Theodorsen x Prandtl-Glauert", lift0 * pg),
        row("c_m, euler2d", r.cm1),
        row("c_m, Theodorsen (incompressible flat plate)", mom0),
        row("c_m, Theodorsen x Prandtl-Glauert", mom0 * pg),
        "",
        f"Mean over the last cycle: c_l = {r.cl_mean:+.5f}, c_m = {r.cm_mean:+.5f}. {periodic}",
        "",
    ]
    if checks:
        md += ["Sensitivity to the discretisation: the same motion with twice the steps a cycle and on the next "
               "finer mesh (each spacing halved), changes against the run above:", "",
               "| run | \\|c_l1\\| /rad | phase (deg) | \\|c_m1\\| /rad | phase (deg) | multigrid cycles a step | s |",
               "|---|---|---|---|---|---|---|",
               f"| this report's ({r.settings['mesh']} mesh, {r.steps_per_cycle} steps) | {abs(r.cl1):.4f} | "
               f"{deg(np.angle(r.cl1)):+.2f} | {abs(r.cm1):.4f} | {deg(np.angle(r.cm1)):+.2f} | {r.pseudo_per_step:.1f} | "
               f"{r.wall_time_s:.0f} |"]
        for label, q in checks:
            md.append(f"| {label} | {abs(q.cl1):.4f} ({abs(q.cl1) / abs(r.cl1) - 1:+.2%}) | {deg(np.angle(q.cl1)):+.2f} "
                      f"({deg(np.angle(q.cl1 / r.cl1)):+.2f}) | {abs(q.cm1):.4f} ({abs(q.cm1) / abs(r.cm1) - 1:+.2%}) | "
                      f"{deg(np.angle(q.cm1)):+.2f} ({deg(np.angle(q.cm1 / r.cm1)):+.2f}) | {q.pseudo_per_step:.1f} | "
                      f"{q.wall_time_s:.0f} |")
        md.append("")
    md += [
        "**Not compared with published CT5 data.** Landon's measured first harmonics (AGARD-R-702) and "
        "the Euler computations that reproduce them are not among this repository's sources; no number "
        "from memory is used. The linear theory above is the scale of the loops, not a reference for a "
        "transonic flow with moving shocks (at M 0.755 the shock motion raises the moment and shifts "
        "the phases). Pin the published values in `tests/flow/test_euler2d.py` once transcribed.",
        "",
    ]
    ctx.write_text("report.md", "\n".join(md))
    return dict(cl1_per_rad=abs(r.cl1), cl1_phase_deg=float(np.degrees(np.angle(r.cl1))),
                cm1_per_rad=abs(r.cm1), cm1_phase_deg=float(np.degrees(np.angle(r.cm1))),
                cl_mean=r.cl_mean, cm_mean=r.cm_mean, pseudo_per_step=r.pseudo_per_step, wall_time_s=r.wall_time_s)


def _loops_figure(ctx: StudyContext, r: PitchingResult, lift_pg: complex, moment_pg: complex) -> None:
    """``loops.png``: the loops of the last cycle with their first-harmonic ellipses, and the histories."""
    m = r.motion
    amp = math.radians(m.alpha1_deg)
    plt = pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    last = slice(len(r.t) - r.steps_per_cycle, len(r.t))
    ph = np.linspace(0.0, 2.0 * np.pi, 200)
    a_deg = m.alpha0_deg + m.alpha1_deg * np.sin(ph)
    for j, (y, Y, mean, name, lin) in enumerate(((r.cl, r.cl1, r.cl_mean, "c_l", lift_pg),
                                                 (r.cm, r.cm1, r.cm_mean, "c_m (c/4, nose-up)", moment_pg))):
        ax[0, j].plot(m.alpha0_deg + np.degrees(r.alpha[last]), y[last], "o-", ms=3, lw=1, color="C0",
                      label=f"euler2d, cycle {r.cycles}")
        ax[0, j].plot(a_deg, mean + np.real(Y * amp * np.exp(1j * (ph - np.pi / 2))), "-", lw=0.8, color="C1",
                      label="its first harmonic")
        ax[0, j].plot(a_deg, mean + np.real(lin * amp * np.exp(1j * (ph - np.pi / 2))), "--", lw=0.8, color="0.4",
                      label="Theodorsen x Prandtl-Glauert (linear, for scale)")
        ax[0, j].set_xlabel("alpha (deg)")
        ax[0, j].set_ylabel(name)
        ax[0, j].grid(alpha=0.3)
        ax[1, j].plot(r.t * 2.0 * m.k / (2.0 * np.pi), y, lw=1)
        ax[1, j].set_xlabel("cycles")
        ax[1, j].set_ylabel(name)
        ax[1, j].grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7, loc="lower right")  # the moment's loop fills its panel
    ctx.save_figure(fig, "loops.png", f"AGARD CT5 on euler2d ({r.settings['mesh']} mesh): NACA 0012, M {m.mach:g}, "
                    f"alpha = {m.alpha0_deg:g} + {m.alpha1_deg:g} sin(wt) deg, k = {m.k:g}, N = {r.steps_per_cycle}/cycle")


STUDY = Study(
    name="euler2d-ct5", description="AGARD CT5 pitching loops and first harmonics on euler2d, beside linear theory",
    run=run, out="agard-ct5/euler2d", solver="euler2d",
    cost="about 7 min with the sensitivity runs (the default), 1 min without",
    options={"steps_per_cycle": Setting(48, "physical steps a pitching cycle"),
             "cycles": Setting(3, "pitching cycles from the steady state (harmonics of the last)"),
             "sensitivity": Setting(True, "also run with twice the steps a cycle and on the next finer mesh")})
