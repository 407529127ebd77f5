"""Validation runs and figures of the ``euler2d`` solver, as functions the CLI and the tests call.

:func:`responses_vs_vstar` runs one coupled simulation per flutter speed index (below, at and above
the flutter point) and plots the pitch and plunge responses; the figure's title names the command
that made it and the commit it was made at.

:func:`ct5_report` runs the AGARD CT5 forced pitching (:func:`forced_pitching`) and writes its
hysteresis loops, first harmonics and time history under ``reports/agard-ct5/euler2d/``.

:func:`transonic_dip` finds the flutter point of a case at several Mach numbers (the transonic dip of
the flutter boundary) and writes it under ``reports/isogai-a/euler2d/transonic-dip/``.

:func:`mesh_report` tabulates the quality of the generated O-grids (cell areas, skewness, aspect and
area ratios, wall spacing, far field) and where their extremes lie, with a figure of one mesh, under
``reports/meshes/euler2d/``.

:func:`steady_report` converges the transonic NACA 0012 on the three mesh levels and, on one level,
with the far field at several radii, and writes the grid and far-field convergence under
``reports/naca0012-steady/euler2d/``.

Command line::

    python -m benchsuite_plugins.flow.euler2d.validation [--vstar 0.75,0.81,0.87] [--scheme hlm4]
        [--n-per-period 40] [--periods 10] [--out reports/isogai-a/euler2d/responses_vs_vstar.png]
    python -m benchsuite_plugins.flow.euler2d.validation ct5 [--steps-per-cycle 48] [--cycles 3]
        [--out reports/agard-ct5/euler2d]
    python -m benchsuite_plugins.flow.euler2d.validation steady [--levels coarse,medium,fine]
        [--far-fields 25,50,100,200,400] [--far-level coarse] [--out reports/naca0012-steady/euler2d]
    python -m benchsuite_plugins.flow.euler2d.validation dip [--machs 0.7,0.75,0.8,0.825,0.85,0.875,0.9]
        [--scheme hlm4] [--n-per-period 40] [--xtol 1e-3] [--out reports/isogai-a/euler2d/transonic-dip]
    python -m benchsuite_plugins.flow.euler2d.validation mesh [--airfoils naca0012,naca64a010]
        [--levels coarse,medium,fine] [--out reports/meshes/euler2d]
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["CT5", "NACA0012_TRANSONIC", "ForcedPitching", "PitchingResult", "SteadyPoint", "ct5_report",
           "far_field_extrapolation", "first_harmonic", "forced_pitching", "main", "mesh_report",
           "transonic_dip",
           "responses_vs_vstar", "steady_report", "steady_solution", "theodorsen_pitching"]

DEFAULT_OUT = "reports/isogai-a/euler2d/responses_vs_vstar.png"


@dataclass(frozen=True)
class ForcedPitching:
    """A forced pitching oscillation of an airfoil about ``x/c = (1 + a)/2``,
    :math:`\\alpha(t) = \\alpha_0 + \\alpha_1 \\sin \\omega t` with :math:`k = \\omega c / (2 U)`."""

    name: str
    airfoil: str
    mach: float
    alpha0_deg: float
    alpha1_deg: float
    k: float
    a: float = -0.5  # pivot, semi-chords from mid-chord (-0.5: the quarter chord)
    source: str = ""


CT5 = ForcedPitching(
    name="agard-ct5", airfoil="naca0012", mach=0.755, alpha0_deg=0.016, alpha1_deg=2.51, k=0.0814,
    source="AGARD CT5: Landon, AGARD-R-702 (1982), data set 3; Davis, AGARD-R-702; NACA 0012 about x/c = 0.25")


@dataclass
class PitchingResult:
    """Time history of a forced pitching run and the first harmonics of its last cycle.

    ``cl1`` and ``cm1`` are complex first harmonics per radian of pitch, relative to the motion:
    :math:`c_l(t) - \\bar c_l \\approx \\mathrm{Re}(c_{l,1} \\alpha_1 e^{i \\omega t})` for
    :math:`\\alpha - \\alpha_0 = \\mathrm{Re}(\\alpha_1 e^{i \\omega t})` (a positive phase leads the
    motion); ``cm`` is nose-up about the pivot.
    """

    motion: ForcedPitching
    t: np.ndarray  # flow time, chords per free-stream speed
    alpha: np.ndarray  # pitch about alpha0, radians
    cl: np.ndarray
    cm: np.ndarray
    cl1: complex
    cm1: complex
    cl_mean: float
    cm_mean: float
    cl1_previous: complex | None  # the same harmonics of the cycle before the last (periodicity check)
    cm1_previous: complex | None
    steps_per_cycle: int
    cycles: int
    pseudo_per_step: float
    wall_time_s: float
    settings: dict = field(default_factory=dict)


def first_harmonic(t, y, omega: float) -> complex:
    """Complex first-harmonic amplitude of ``y(t)`` sampled over whole periods: ``y ~ Re(Y e^{i omega t})``."""
    return complex(2.0 * np.mean(np.asarray(y) * np.exp(-1j * omega * np.asarray(t))))


def forced_pitching(motion: ForcedPitching, steps_per_cycle: int = 48, cycles: int = 3,
                    settings: dict | None = None, progress=None) -> PitchingResult:
    """Run ``euler2d`` through ``cycles`` cycles of a forced pitching motion from its steady state at
    ``alpha0`` and take the first harmonics of the last cycle.

    The pitch is imposed through the flow solver's interface (``advance(q, qdot)`` with the plunge
    zero); with :math:`V^* = 2` and :math:`\\mu = 1` the structural time :math:`\\omega_\\alpha t` is the flow
    time :math:`t U / c`, so ``dt`` is in chords per free-stream speed.
    """
    from benchsuite.api import Case, RunSetup
    from benchsuite.structure import typical_section
    from benchsuite_plugins.flow.euler2d.solver import Euler2D

    settings = dict(settings or {})
    s = Euler2D(**{**settings, "alpha0": motion.alpha0_deg})  # the motion's mean angle wins
    s.setup_section(motion.airfoil, motion.mach, a=motion.a)
    case = Case(name=motion.name, structure=dict(kind="typical-section", a=motion.a, x_alpha=0.0, r_alpha2=0.25,
                                                 omega_ratio=1.0, mu=1.0),
                mach=motion.mach, default_solver="euler2d", vstar=2.0, airfoil=motion.airfoil)
    st = typical_section(motion.a, 0.0, 0.25, 1.0, 1.0)
    omega = 2.0 * motion.k
    amp = math.radians(motion.alpha1_deg)
    dt = 2.0 * math.pi / omega / steps_per_cycle
    t0 = time.perf_counter()
    s.start(RunSetup(case=case, structure=st, vstar=2.0, dt=dt, q0=np.zeros(2),
                     qdot0=np.array([0.0, amp * omega])))
    n = steps_per_cycle * cycles
    t, al, cl, cm = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        tau = (k + 1) * dt
        al[k] = amp * math.sin(omega * tau)
        s.advance(np.array([0.0, al[k]]), np.array([0.0, amp * omega * math.cos(omega * tau)]))
        c = s.coefficients()
        t[k], cl[k], cm[k] = tau, c["cl"], c["cm"]
        if progress is not None and (k + 1) % steps_per_cycle == 0:
            progress((k + 1) // steps_per_cycle, cycles)
    def harmonics(c):
        cyc = slice((c - 1) * steps_per_cycle, c * steps_per_cycle)
        A = first_harmonic(t[cyc], al[cyc], omega)  # amp e^{-i pi/2}: the motion's own phase
        return first_harmonic(t[cyc], cl[cyc], omega) / A, first_harmonic(t[cyc], cm[cyc], omega) / A

    last = slice(n - steps_per_cycle, n)
    cl1, cm1 = harmonics(cycles)
    cl1p, cm1p = harmonics(cycles - 1) if cycles > 1 else (None, None)
    return PitchingResult(
        motion=motion, t=t, alpha=al, cl=cl, cm=cm, cl1=cl1, cm1=cm1, cl1_previous=cl1p, cm1_previous=cm1p,
        cl_mean=float(cl[last].mean()), cm_mean=float(cm[last].mean()), steps_per_cycle=steps_per_cycle,
        cycles=cycles, pseudo_per_step=s.counters.pseudo_iterations / max(1, s.counters.fluid_solves),
        wall_time_s=time.perf_counter() - t0, settings=dict(s.settings))


def theodorsen_pitching(k: float, a: float) -> tuple[complex, complex]:
    """Incompressible flat-plate lift and moment (about the pivot, nose-up) per radian of pitch about
    ``a``, first harmonics relative to the motion (Theodorsen 1935; Bisplinghoff, Ashley & Halfman,
    *Aeroelasticity*, 1955, sec. 5-6, with :math:`h = 0`):

    .. math::
        c_l / \\alpha = \\pi (i k + k^2 a) + 2 \\pi C(k) \\left[1 + i k (\\tfrac12 - a)\\right],

        c_m / \\alpha = \\tfrac{\\pi}{2} \\left[k^2 (\\tfrac18 + a^2) - i k (\\tfrac12 - a)\\right]
            + \\pi (a + \\tfrac12) C(k) \\left[1 + i k (\\tfrac12 - a)\\right]

    (:math:`c_l = L / (q c)`, :math:`c_m = M_a / (q c^2)`, :math:`k = \\omega b / U`), with the exact
    :math:`C(k) = H_1^{(2)}(k) / (H_1^{(2)}(k) + i H_0^{(2)}(k))`.  About the quarter chord
    (:math:`a = -1/2`) the circulatory moment vanishes: :math:`c_m / \\alpha = \\tfrac{\\pi}{2} (\\tfrac38 k^2 - i k)`.
    """
    from scipy.special import hankel2

    Ck = complex(hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k)))
    lift = np.pi * (1j * k + k * k * a) + 2.0 * np.pi * Ck * (1.0 + 1j * k * (0.5 - a))
    # moment about the pivot (nose-up), per unit q c^2: Theodorsen's M_a / (2 rho U^2 b^2)
    moment = (0.5 * np.pi * (k * k * (0.125 + a * a) - 1j * k * (0.5 - a))
              + np.pi * (a + 0.5) * Ck * (1.0 + 1j * k * (0.5 - a)))
    return complex(lift), complex(moment)


def _provenance(command: str, commit: str) -> list[str]:
    """A validation report's header lines: the command, date, commit and machine that made it."""
    from benchsuite.store import machine_info

    mi = machine_info()
    return [f"- Produced by: `{command}`",
            f"- Date: {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}",
            f"- Git commit: `{commit}`",
            f"- Machine: {mi['hostname']}, {mi['cores']} cores, {mi['cpu_model']} (Python {mi['python']}, numpy {mi['numpy']})"]


def _short(commit: str) -> str:
    """A commit for a figure's title: 12 digits, and ``+dirty`` where the tree was (the JSON keeps it whole)."""
    return commit[:12] + ("+dirty" if commit.endswith("+dirty") else "")


def _save_figure(fig, path, title: str, command: str, commit: str, dpi: int = 110) -> None:
    """Title a report's figure with what it shows and the command and commit that made it, save, close."""
    import matplotlib.pyplot as plt

    fig.suptitle(f"{title}\nmade by: {command}  @ {_short(commit)}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def responses_vs_vstar(case: str = "isogai-a", vstars=(0.75, 0.81, 0.87), scheme: str = "hlm4",
                       n_per_period: int = 40, periods: float = 10.0, out: str | Path = DEFAULT_OUT,
                       solver_settings: dict | None = None, command: str | None = None,
                       progress=None) -> dict:
    """Pitch and plunge responses of a case at several ``V*`` on ``euler2d``; writes the figure and a
    JSON summary beside it (``.json``: growth rate, frequency, cost of each run).

    Parameters
    ----------
    case : str
        Case name or TOML path.
    vstars : sequence of float
        Flutter speed indices, e.g. below, at and above the flutter point.
    scheme, n_per_period, periods
        Coupling scheme, steps per reference flutter period, flutter periods per run.
    out : path
        Figure file (PNG).
    command : str, optional
        The command line to name in the figure's title (default: this process's).
    progress : callable, optional
        ``progress(vstar, response)`` after each run.

    Returns
    -------
    dict
        ``{"runs": [...], "figure": path, "command": ..., "commit": ...}``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchsuite.simulate import make_solver, resolve_case, simulate
    from benchsuite.store import git_commit

    c = resolve_case(case)
    flow = make_solver(c, "euler2d", solver_settings)
    command = command or " ".join(shlex.quote(a) for a in [Path(sys.argv[0]).name, *sys.argv[1:]])
    commit = git_commit()
    runs = []
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for v in vstars:
        t0 = time.perf_counter()
        r = simulate(c, flow, scheme, vstar=float(v), n_per_period=n_per_period, periods=periods)
        ident = r.identify()
        runs.append(dict(vstar=float(v), status=r.status, growth_rate=float(ident.growth_rate),
                         frequency=float(ident.frequency), steps=len(r.t) - 1, fluid_solves=r.fluid_solves,
                         pseudo_iterations=r.pseudo_iterations, wall_time_s=time.perf_counter() - t0))
        label = f"V* = {v:.5g}: growth {ident.growth_rate:+.2e}, omega {ident.frequency:.3f}"
        axes[0].plot(r.t, np.degrees(r.q[:, 1]), lw=1.0, label=label)
        axes[1].plot(r.t, r.q[:, 0], lw=1.0, label=label)
        if progress is not None:
            progress(v, r)
    axes[0].set_ylabel("pitch alpha (deg)")
    axes[1].set_ylabel("plunge h/b (positive down)")
    axes[1].set_xlabel("tau = omega_alpha t")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    ref = c.reference("euler2d")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _save_figure(fig, out, f"{c.name}: euler2d ({flow.settings['mesh']} mesh), {scheme}, N = {n_per_period}, "
                 f"M = {c.mach:g}; reference V_f* = {ref.get('flutter_speed_index', '?')}", command, commit, dpi=120)
    summary = dict(case=c.name, solver="euler2d", scheme=scheme, n_per_period=n_per_period, periods=periods,
                   command=command, commit=commit, runs=runs, figure=str(out))
    out.with_suffix(".json").write_text(json.dumps(summary, indent=1))
    return summary


CT5_OUT = "reports/agard-ct5/euler2d"
CT5_SETTINGS = dict(pseudo_tol=1e-2, pseudo_max_iter=150)  # the slow test's (the solver defaults since 05e15db, stated)


def ct5_report(out: str | Path = CT5_OUT, steps_per_cycle: int = 48, cycles: int = 3, settings: dict | None = None,
               command: str | None = None, progress=None, sensitivity: bool = False) -> PitchingResult:
    """The AGARD CT5 forced pitching on ``euler2d``: ``report.md`` (first harmonics of c_l and c_m
    about the quarter chord, beside the incompressible theory scaled by Prandtl-Glauert for scale),
    ``loops.png`` (the hysteresis loops of the last cycle and the time histories) and
    ``history.csv`` under ``out``.

    No published CT5 numbers are compared: neither Landon's measured first harmonics nor an Euler
    computation's are in this repository's sources, and numbers from memory are not a source.  The
    report says so; the linear theory is context for the size and sign of the loops, not a check.
    With ``sensitivity`` it runs the motion again with twice the steps a cycle and on the next finer
    mesh level and tabulates how much the harmonics move: the discretisation's own share of any
    difference from published data.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchsuite.store import atomic_write_text, git_commit

    settings = dict(CT5_SETTINGS if settings is None else settings)
    command = command or " ".join(shlex.quote(a) for a in [Path(sys.argv[0]).name, *sys.argv[1:]])
    commit = git_commit()
    r = forced_pitching(CT5, steps_per_cycle, cycles, settings, progress=progress)
    m = CT5
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lift0, mom0 = theodorsen_pitching(m.k, m.a)
    pg = 1.0 / math.sqrt(1.0 - m.mach**2)
    amp = math.radians(m.alpha1_deg)
    deg = math.degrees
    # history
    lines = ["t,alpha_deg,cl,cm"] + [f"{t:.8g},{deg(a) + m.alpha0_deg:.8g},{cl:.8g},{cm:.8g}"
                                      for t, a, cl, cm in zip(r.t, r.alpha, r.cl, r.cm)]
    atomic_write_text(out / "history.csv", "\n".join(lines) + "\n")
    # figure: loops of the last cycle with their first-harmonic ellipses, and the histories
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    last = slice(len(r.t) - r.steps_per_cycle, len(r.t))
    ph = np.linspace(0.0, 2.0 * np.pi, 200)
    a_deg = m.alpha0_deg + m.alpha1_deg * np.sin(ph)
    for j, (y, Y, mean, name, lin) in enumerate(((r.cl, r.cl1, r.cl_mean, "c_l", lift0 * pg),
                                                 (r.cm, r.cm1, r.cm_mean, "c_m (c/4, nose-up)", mom0 * pg))):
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
    _save_figure(fig, out / "loops.png", f"AGARD CT5 on euler2d ({r.settings['mesh']} mesh): NACA 0012, M {m.mach:g}, "
                 f"alpha = {m.alpha0_deg:g} + {m.alpha1_deg:g} sin(wt) deg, k = {m.k:g}, N = {r.steps_per_cycle}/cycle",
                 command, commit)

    periodic = ""
    if r.cl1_previous is not None:
        periodic = (f"Periodicity: from cycle {r.cycles - 1} to {r.cycles} the first harmonics change by "
                    f"{abs(r.cl1) / abs(r.cl1_previous) - 1:+.2%} in |c_l1| "
                    f"({deg(np.angle(r.cl1 / r.cl1_previous)):+.2f} deg) and "
                    f"{abs(r.cm1) / abs(r.cm1_previous) - 1:+.2%} in |c_m1| "
                    f"({deg(np.angle(r.cm1 / r.cm1_previous)):+.2f} deg).")

    checks = []
    if sensitivity:
        from benchsuite_plugins.flow.euler2d.mesh import LEVELS

        levels = list(LEVELS)
        base_level = r.settings["mesh"]
        finer = levels[levels.index(base_level) + 1] if levels.index(base_level) + 1 < len(levels) else None
        variants = [(f"{2 * steps_per_cycle} steps a cycle", 2 * steps_per_cycle, settings)]
        if finer is not None:
            variants.append((f"{finer} mesh", steps_per_cycle, dict(settings, mesh=finer)))
        for label, n, st in variants:
            checks.append((label, forced_pitching(CT5, n, cycles, st, progress=progress)))

    def row(name, Y, unit=1.0):
        return f"| {name} | {abs(Y) / unit:.4g} | {abs(Y) * math.pi / 180 / unit:.4g} | {deg(np.angle(Y)):+.1f} |"

    md = [
        "# AGARD CT5: NACA 0012 pitching about the quarter chord, on `euler2d`",
        "",
        *_provenance(command, commit),
        f"- Case: {m.source}; M = {m.mach:g}, alpha = {m.alpha0_deg:g} + {m.alpha1_deg:g} sin(omega t) deg, "
        f"k = omega c / 2U = {m.k:g}",
        f"- Run: {r.settings['mesh']} mesh, {r.cycles} cycles from the steady state at alpha0, "
        f"{r.steps_per_cycle} steps a cycle (time order {r.settings['time_order']}), pseudo_tol {r.settings['pseudo_tol']:g}; "
        f"{r.pseudo_per_step:.1f} multigrid cycles a step; {r.wall_time_s:.0f} s",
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
    atomic_write_text(out / "report.md", "\n".join(md))
    return r


STEADY_OUT = "reports/naca0012-steady/euler2d"
# AGARD-AR-211 case 1 and its grid-converged Euler values (Vassberg & Jameson, J. Aircraft 47(4), 2010:
# O-meshes up to 4096 x 4096 cells reaching about 150 chords; the values the slow tests take)
NACA0012_TRANSONIC = dict(airfoil="naca0012", mach=0.8, alpha_deg=1.25, cl=0.3513, cd=0.02257,
                          source="Vassberg & Jameson, J. Aircraft 47(4) 2010 (AGARD-AR-211 case 1)")


@dataclass
class SteadyPoint:
    """One converged steady solution (:func:`steady_solution`)."""

    level: str
    far_field: float
    cells: int
    cl: float
    cd: float
    cm: float
    iterations: int
    cached: bool
    wall_time_s: float  # of the steady iterations when they ran (a cached state keeps its own; nan if it has none)


def steady_solution(level: str, far_field: float | None = None, case: dict | None = None) -> SteadyPoint:
    """The steady state of ``case`` (default :data:`NACA0012_TRANSONIC`) on a mesh level, its far field
    at ``far_field`` chords (default the level's); cached on disk like every steady state."""
    from benchsuite_plugins.flow.euler2d.solver import Euler2D

    c = dict(NACA0012_TRANSONIC if case is None else case)
    s = Euler2D(mesh=level, alpha0=c["alpha_deg"])
    s.setup_section(c["airfoil"], c["mach"], a=-0.5, far_field=far_field)
    i = s.steady_info
    return SteadyPoint(level=level, far_field=float(s.mesh.far_field), cells=int(s.mesh.n_cells), cl=float(i["cl"]),
                       cd=float(i["cd"]), cm=float(i["cm"]), iterations=int(i["iterations"]),
                       cached=bool(i.get("cached", False)), wall_time_s=float(i.get("wall_time_s", math.nan)))


def far_field_extrapolation(R1: float, f1: float, R2: float, f2: float) -> float:
    """The value at an infinitely distant boundary from two radii, for an error in :math:`1/R`:
    :math:`f = f_\\infty - b / R`, the far-field truncation of a lifting section whose boundary imposes
    the free stream without the circulation's point-vortex correction (its induced velocity
    :math:`\\Gamma / 2 \\pi R` is what the boundary leaves out; Thomas & Salas, AIAA J. 24(7), 1986)."""
    return (R2 * f2 - R1 * f1) / (R2 - R1)


def steady_report(out: str | Path = STEADY_OUT, levels=("coarse", "medium", "fine"),
                  far_fields=(25.0, 50.0, 100.0, 200.0, 400.0), far_level: str = "coarse",
                  command: str | None = None, progress=None) -> dict:
    """The transonic NACA 0012 (:data:`NACA0012_TRANSONIC`) on ``euler2d``: grid convergence over the
    mesh levels at the default 100-chord far field, and the far field's own convergence on one level;
    writes ``report.md``, ``points.csv`` and ``convergence.png`` under ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchsuite.report import difference_order
    from benchsuite.store import atomic_write_text, git_commit

    command = command or " ".join(shlex.quote(a) for a in [Path(sys.argv[0]).name, *sys.argv[1:]])
    commit = git_commit()
    ref = NACA0012_TRANSONIC
    grid = []
    for lv in levels:
        grid.append(steady_solution(lv))
        if progress is not None:
            progress(grid[-1])
    far = []
    for R in far_fields:
        far.append(steady_solution(far_level, R))
        if progress is not None:
            progress(far[-1])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = ["kind,level,far_field,cells,cl,cd,cm,iterations,cached,wall_time_s"]
    for kind, pts in (("grid", grid), ("far_field", far)):
        rows += [f"{kind},{q.level},{q.far_field:g},{q.cells},{q.cl:.10g},{q.cd:.10g},{q.cm:.10g},{q.iterations},"
                 f"{int(q.cached)},{q.wall_time_s:.1f}" for q in pts]
    atomic_write_text(out / "points.csv", "\n".join(rows) + "\n")

    def rel(x, r):
        return f"{x / r - 1:+.2%}"

    summary = dict(command=command, commit=commit, grid=[vars(q) for q in grid], far_field=[vars(q) for q in far])
    md = [
        "# Transonic NACA 0012 (M 0.8, 1.25 deg) on `euler2d`: grid and far-field convergence",
        "",
        *_provenance(command, commit),
    ]
    md += [f"- Reference: cl = {ref['cl']}, cd = {ref['cd']}, {ref['source']}: grid-converged Euler values "
           "on O-meshes reaching about 150 chords",
           "- Steady states converged to a residual drop of 1e-6 (the solver's `steady_drop`), cached under "
           "`$BENCHSUITE_CACHE_DIR/euler2d` (`cached`: loaded, not recomputed, in this run; `s`: the wall time "
           "of its steady iterations when they ran, — where the cached state predates that record)", ""]
    md += ["## Grid convergence (far field at 100 chords)", "",
           "| level | cells | cl | cd | cm (c/4) | cl vs ref | cd vs ref | iterations | s |", "|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {q.level} | {q.cells} | {q.cl:.5f} | {q.cd:.6f} | {q.cm:+.5f} | {rel(q.cl, ref['cl'])} | {rel(q.cd, ref['cd'])} "
           f"| {q.iterations}{' (cached)' if q.cached else ''} | {_secs(q.wall_time_s)} |" for q in grid]
    if len(grid) == 3:
        lines = []
        for name in ("cl", "cd", "cm"):
            # the sweep reports' estimator, with the cells a chord (1, 2, 4) in place of the steps a period
            p, f = difference_order([1, 2, 4], [getattr(q, name) for q in grid])
            summary[f"grid_order_{name}"], summary[f"grid_extrapolated_{name}"] = p, f
            lines.append(f"{name}: observed order {p:.2f}, extrapolated {f:.6g}" if f is not None
                         else f"{name}: no monotone convergence with shrinking changes")
        md += ["", "Each level halves the spacings of the one before; the observed order and the Richardson "
               "extrapolation of the three levels (Roache 1998; "
               "`benchsuite.report.difference_order`): " + "; ".join(lines) + "."]
    md += ["", f"## Far-field convergence ({far_level} mesh, the same {far[0].cells if far else ''} cells, "
           "the layers stretched to reach the boundary)", "",
           "| far field (chords) | cl | cd | cm (c/4) | cl vs ref | cd vs ref | cl change | cd change | iterations | s |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for k, q in enumerate(far):
        dcl = f"{q.cl - far[k - 1].cl:+.5f}" if k else "—"
        dcd = f"{q.cd - far[k - 1].cd:+.6f}" if k else "—"
        md.append(f"| {q.far_field:g} | {q.cl:.5f} | {q.cd:.6f} | {q.cm:+.5f} | {rel(q.cl, ref['cl'])} | "
                  f"{rel(q.cd, ref['cd'])} | {dcl} | {dcd} | {q.iterations}{' (cached)' if q.cached else ''} | "
                  f"{_secs(q.wall_time_s)} |")
    if len(far) >= 3:
        a, b, c = sorted(far, key=lambda q: q.far_field)[-3:]
        ratio_cl = (b.cl - a.cl) / (c.cl - b.cl)
        ratio_cd = (b.cd - a.cd) / (c.cd - b.cd)
        ratio_1r = (1.0 / a.far_field - 1.0 / b.far_field) / (1.0 / b.far_field - 1.0 / c.far_field)
        cl_inf = far_field_extrapolation(b.far_field, b.cl, c.far_field, c.cl)
        cd_inf = far_field_extrapolation(b.far_field, b.cd, c.far_field, c.cd)
        summary.update(far_ratio_cl=ratio_cl, far_ratio_cd=ratio_cd, far_cl_inf=cl_inf, far_cd_inf=cd_inf)
        md += ["", f"The last two changes shrink by {ratio_cl:.2f} (cl) and {ratio_cd:.2f} (cd) from {a.far_field:g}-"
               f"{b.far_field:g} to {b.far_field:g}-{c.far_field:g} chords (an error in 1/R gives {ratio_1r:.3g}): the far "
               "field's truncation error (the outer layers also coarsen as they stretch to reach the boundary, so "
               "the fit carries that change of the outer grid too). "
               f"Extrapolated in 1/R from {b.far_field:g} and {c.far_field:g} chords: cl = {cl_inf:.5f} "
               f"({rel(cl_inf, ref['cl'])}), cd = {cd_inf:.6f} ({rel(cd_inf, ref['cd'])}). The boundary imposes the "
               "free stream's Riemann invariant without a point-vortex correction, so the circulation's induced "
               "velocity, Gamma / (2 pi R), is what it leaves out; the default 100 chords costs about "
               f"{rel(next((q.cl for q in far if q.far_field == 100.0), math.nan), cl_inf)} of the lift."]
        base = next((q for q in far if q.far_field == 100.0), None)
        if base is not None and summary.get("grid_extrapolated_cl") is not None \
                and summary.get("grid_extrapolated_cd") is not None:
            cl_both = summary["grid_extrapolated_cl"] + cl_inf - base.cl
            cd_both = summary["grid_extrapolated_cd"] + cd_inf - base.cd
            summary.update(estimate_cl=cl_both, estimate_cd=cd_both)
            md += ["", f"Both limits together, taking the two errors to add (the grid-extrapolated values at 100 chords "
                   f"plus the far-field change from 100 chords to infinity on the {far_level} mesh): "
                   f"cl = {cl_both:.5f} ({rel(cl_both, ref['cl'])}), cd = {cd_both:.6f} ({rel(cd_both, ref['cd'])}) "
                   "against the reference. The remainder is not resolved further here: the sections differ (this one "
                   "closes its trailing edge by the usual change of the last thickness coefficient, the reference's is "
                   "the NACA 0012 extended in chord to a sharp edge), the reference's far field is at about 150 chords, "
                   "and the two errors need not add."]
    md.append("")
    atomic_write_text(out / "report.md", "\n".join(md))
    # figure: cl and cd against 1/R (far field) and against the relative spacing (grid levels)
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    for j, name in enumerate(("cl", "cd")):
        if far:
            x = [1.0 / q.far_field for q in far]
            ax[0, j].plot(x, [getattr(q, name) for q in far], "o-", label=f"euler2d, {far_level} mesh")
            if f"far_{name}_inf" in summary:
                ax[0, j].plot([0.0], [summary[f"far_{name}_inf"]], "s", color="C1", label="extrapolated in 1/R")
            ax[0, j].axhline(ref[name], color="0.4", ls="--", lw=0.8, label="Vassberg & Jameson 2010")
            ax[0, j].set_xlabel("1 / far-field radius (1/chords)")
            ax[0, j].set_xlim(left=-0.002)
        if grid:
            h = [LEVEL_SPACING.get(q.level, math.nan) for q in grid]
            ax[1, j].plot(h, [getattr(q, name) for q in grid], "o-", label="euler2d, far field 100 chords")
            ax[1, j].axhline(ref[name], color="0.4", ls="--", lw=0.8, label="Vassberg & Jameson 2010")
            ax[1, j].set_xlabel("spacing relative to the coarse mesh")
            ax[1, j].set_xlim(left=0.0)
        for a_ in ax[:, j]:
            a_.set_ylabel(name)
            a_.grid(alpha=0.3)
            a_.legend(fontsize=7)
    _save_figure(fig, out / "convergence.png", "NACA 0012, M 0.8, 1.25 deg on euler2d: far-field (top) and grid "
                 "(bottom) convergence", command, commit)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def _secs(x: float) -> str:
    return f"{x:.0f}" if math.isfinite(x) else "—"


LEVEL_SPACING = {"coarse": 1.0, "medium": 0.5, "fine": 0.25}  # each level halves every spacing (mesh notes)


DIP_OUT = "reports/isogai-a/euler2d/transonic-dip"


def _dip_config(case, scheme, n_per_period, periods, xtol, settings) -> dict:
    """What a stored flutter point of :func:`transonic_dip` depends on (a stored point with another
    configuration is recomputed; the start guess only changes the runs that find the root)."""
    from benchsuite_plugins.flow.euler2d.solver import SCHEME_VERSION

    return dict(case=case.name, structure=dict(case.structure), scheme=scheme, n_per_period=int(n_per_period),
                periods=float(periods), xtol=float(xtol), settings=dict(sorted((settings or {}).items())),
                case_settings=dict(sorted(case.solver_settings.get("euler2d", {}).items())),
                flutter_frequency=case.reference("euler2d").get("flutter_frequency"), version=SCHEME_VERSION)


def transonic_dip(machs=(0.7, 0.75, 0.8, 0.825, 0.85, 0.875, 0.9), case: str = "isogai-a", scheme: str = "hlm4",
                  n_per_period: int = 40, periods: float | None = None, xtol: float = 1e-3,
                  start: float | None = None, solver_settings: dict | None = None, out: str | Path = DIP_OUT,
                  command: str | None = None, progress=None) -> list[dict]:
    """The flutter speed index and frequency of a case on ``euler2d`` against the Mach number: one
    flutter search (:func:`benchsuite.flutter.find_flutter`, relative ``xtol``) per Mach number at
    ``n_per_period`` steps per reference flutter period.

    Each point is stored as ``points/M<mach>.json`` under ``out`` with the configuration it depends
    on, and reused by a later call with the same configuration (so that several processes can share
    the Mach numbers and a last call writes the whole report). The searches run in the order given,
    each starting from the previous point's flutter speed (``start``, else the case's reference, for
    the first). The time step is the reference flutter period over ``n_per_period`` at every Mach
    number (the case's ``flutter_frequency``), so the steps per actual period vary with the flutter
    frequency. Writes ``report.md``, ``dip.csv`` and ``dip.png``; returns the points."""
    import dataclasses

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchsuite.flutter import find_flutter
    from benchsuite.simulate import make_solver, reference_flutter, resolve_case
    from benchsuite.store import atomic_write_text, git_commit

    command = command or " ".join(shlex.quote(a) for a in [Path(sys.argv[0]).name, *sys.argv[1:]])
    commit = git_commit()
    base = resolve_case(case)
    periods = float(base.periods if periods is None else periods)
    out = Path(out)
    (out / "points").mkdir(parents=True, exist_ok=True)
    cfg = _dip_config(base, scheme, n_per_period, periods, xtol, solver_settings)
    points = []
    guess = start
    for M in machs:
        path = out / "points" / f"M{float(M):.4f}.json"
        pt = None
        if path.exists():
            stored = json.loads(path.read_text())
            if stored.get("config") == cfg:
                pt = dict(stored, reused=True)
        if pt is None:
            c = dataclasses.replace(base, mach=float(M))
            flow = make_solver(c, "euler2d", solver_settings)
            v0 = guess if guess is not None else reference_flutter(c, flow)[0]
            t0 = time.perf_counter()
            r = find_flutter(c, flow, scheme, n_per_period, periods=periods, vstar_guess=v0, step=0.1, xtol=xtol)
            pt = dict(mach=float(M), flutter_speed_index=r.flutter_speed_index, flutter_frequency=r.flutter_frequency,
                      status=r.status, start=float(v0), runs=list(r.runs),
                      steady=dict(flow.steady_info) if hasattr(flow, "steady_info") else {},
                      wall_time_s=time.perf_counter() - t0, commit=commit, config=cfg)
            atomic_write_text(path, json.dumps(pt, indent=1, default=float) + "\n")
            pt["reused"] = False
        if pt["flutter_speed_index"] is not None:
            guess = pt["flutter_speed_index"]
        points.append(pt)
        if progress is not None:
            progress(pt)

    ref_v = base.reference("euler2d").get("flutter_speed_index")
    rows = ["mach,flutter_speed_index,flutter_frequency,status,runs,wall_time_s"]
    rows += [f"{p['mach']:g},{'' if p['flutter_speed_index'] is None else format(p['flutter_speed_index'], '.8g')},"
             f"{'' if p['flutter_frequency'] is None else format(p['flutter_frequency'], '.6g')},{p['status']},"
             f"{len(p['runs'])},{p['wall_time_s']:.1f}" for p in points]
    atomic_write_text(out / "dip.csv", "\n".join(rows) + "\n")
    md = [f"# {base.name} on `euler2d`: the flutter boundary against the Mach number (the transonic dip)", "",
          *_provenance(command, commit),
          f"- Case: {base.title}",
          f"- Flutter searches: `benchsuite.flutter.find_flutter`, {scheme}, N = {n_per_period} steps per reference "
          f"flutter period (omega_f = {cfg['flutter_frequency']} omega_alpha at every Mach number, so the steps per "
          f"actual period follow the flutter frequency), {periods:g} periods a run, the root to a relative "
          f"{xtol:g}; mesh and solver settings the case's ({cfg['case_settings'] or 'defaults'}"
          f"{', ' + str(cfg['settings']) if cfg['settings'] else ''})",
          "- Each point is stored under `points/` with its configuration and reused by a later run with the "
          "same one (`reused`); `s` is the wall time of its search when it ran", "",
          "| Mach | V_f* | omega_f / omega_alpha | status | runs | steady start-up | s |", "|---|---|---|---|---|---|---|"]
    for p in points:
        v = "—" if p["flutter_speed_index"] is None else f"{p['flutter_speed_index']:.4f}"
        w = "—" if p["flutter_frequency"] is None else f"{p['flutter_frequency']:.4f}"
        st = p.get("steady") or {}
        sm = f"{st.get('iterations', '?')} iterations{' (fallback smoother)' if 'fallback' in str(st.get('smoother', '')) else ''}"
        md.append(f"| {p['mach']:g} | {v} | {w} | {p['status']}{' (reused)' if p.get('reused') else ''} | "
                  f"{len(p['runs'])} | {sm} | {_secs(p['wall_time_s'])} |")
    found = [p for p in points if p["flutter_speed_index"] is not None]
    if found:
        low = min(found, key=lambda p: p["flutter_speed_index"])
        md += ["", f"The lowest flutter speed index of these Mach numbers is {low['flutter_speed_index']:.4f} at M "
               f"{low['mach']:g}."]
    if ref_v is not None:
        md += ["", f"At M {base.mach:g} the case's reference (the paper's Euler value) is V_f* = {ref_v}."]
    md += ["", "A search brackets a sign change of the growth rate from its start and refines it; where the growth "
           "rate changes sign more than once along V* (a multi-valued boundary) it finds the one its bracket "
           "meets first, and a root whose growing side turns outside 0.5-2 times the reference flutter frequency "
           "is a parasitic mode's (status `unstable`). The runs of each search, in the order they ran (V*, growth "
           "rate per unit tau = omega_alpha t, omega / omega_alpha):", ""]
    for p in points:
        md.append(f"- M {p['mach']:g} (from {p['start']:.4g}): " + "; ".join(
            f"{r['vstar']:.4f} {r['growth_rate']:+.4f} {r['frequency']:.3f}" for r in p["runs"]))
    md.append("")
    atomic_write_text(out / "report.md", "\n".join(md))

    fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    if found:
        ax[0].plot([p["mach"] for p in found], [p["flutter_speed_index"] for p in found], "o-", label=f"euler2d, {scheme}")
        ax[1].plot([p["mach"] for p in found], [p["flutter_frequency"] for p in found], "o-")
    if ref_v is not None:
        ax[0].plot([base.mach], [ref_v], "s", color="C3", label="Zhang, Jiang & Ye (2007), M 0.8")
    ax[0].set_ylabel("flutter speed index V_f*")
    ax[1].set_ylabel("omega_f / omega_alpha")
    ax[1].set_xlabel("Mach number")
    for a_ in ax:
        a_.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    _save_figure(fig, out / "dip.png", f"{base.name}: flutter boundary on euler2d "
                 f"({cfg['case_settings'].get('mesh', 'coarse')} mesh), N = {n_per_period}", command, commit)
    return points


MESH_OUT = "reports/meshes/euler2d"


def _skew_deg(cos: float) -> float:
    """A cell's skewness as its edges' departure from a right angle, degrees, from ``|cos|`` of their angle."""
    return 90.0 - math.degrees(math.acos(min(max(cos, 0.0), 1.0)))


def mesh_report(out: str | Path = MESH_OUT, airfoils=("naca0012", "naca64a010"), levels=("coarse", "medium", "fine"),
                figure=("naca64a010", "coarse"), command: str | None = None) -> list[dict]:
    """The quality of the generated O-grids (:func:`~benchsuite_plugins.flow.euler2d.mesh.mesh_quality`
    and where its extremes lie) for each section and level, and a figure of one mesh; writes
    ``report.md``, ``quality.csv`` and ``mesh.png`` under ``out`` and returns the table's rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from benchsuite.store import atomic_write_text, git_commit
    from benchsuite_plugins.flow.euler2d.mesh import make_mesh, mesh_quality, quality_extremes

    command = command or " ".join(shlex.quote(a) for a in [Path(sys.argv[0]).name, *sys.argv[1:]])
    commit = git_commit()
    rows = []
    for af in airfoils:
        for lv in levels:
            m = make_mesh(af, lv)
            rows.append(dict(airfoil=af, level=lv, ni=m.ni, nj=m.nj, **mesh_quality(m), where=quality_extremes(m)))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = ["n_cells", "wall_spacing", "min_area", "max_skewness", "max_wall_skewness", "max_aspect_ratio",
            "max_area_ratio", "max_area_ratio_i", "far_field_distance"]
    csv = ["airfoil,level,ni,nj," + ",".join(keys)]
    csv += [f"{r['airfoil']},{r['level']},{r['ni']},{r['nj']}," + ",".join(f"{r[k]:.10g}" for k in keys) for r in rows]
    atomic_write_text(out / "quality.csv", "\n".join(csv) + "\n")

    def at(r, name):
        i, j, x, y = r["where"][name]
        return f"({i}, {j}) at ({x:.4g}, {y:.3g})"

    md = ["# The `euler2d` O-grids: quality of the generated meshes", "", *_provenance(command, commit),
          "- Generator: `benchsuite_plugins.flow.euler2d.mesh.make_mesh` (layers marched out along smoothed "
          "normals with geometric spacing, blended into a circle of 100 chords; the module notes); no mesh file "
          "is read or stored", "",
          "Skewness is the departure of a cell's mean `i` and `j` edges from a right angle; the aspect ratio "
          "that of their lengths; the area ratios compare a cell with its neighbour in `j` (outward) and in "
          "`i` (around the section); the wall spacing is the mean height of the wall cells; the far field is "
          "the smallest distance from the section to the outer boundary, in chords.", "",
          "| section | level | cells | wall spacing | min area | max skewness (deg) | wall layer (deg) | "
          "max aspect ratio | max area ratio, j | max area ratio, i | far field |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['airfoil']} | {r['level']} | {r['ni']} x {r['nj']} = {r['n_cells']} | {r['wall_spacing']:.2e} "
                  f"| {r['min_area']:.2e} | {_skew_deg(r['max_skewness']):.1f} | {_skew_deg(r['max_wall_skewness']):.1f} "
                  f"| {r['max_aspect_ratio']:.1f} | {r['max_area_ratio']:.2f} | {r['max_area_ratio_i']:.2f} "
                  f"| {r['far_field_distance']:.1f} |")
    md += ["", "Where the extremes lie (cell `(i, j)`, `i` from the trailing edge along the lower surface, `j` "
           "from the wall; its centre in chords, the leading edge at x = 0):", "",
           "| section | level | min area | max skewness | max aspect ratio | max area ratio, j | max area ratio, i |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['airfoil']} | {r['level']} | " + " | ".join(
            at(r, n) for n in ("min_area", "max_skewness", "max_aspect_ratio", "max_area_ratio", "max_area_ratio_i"))
            + " |")
    bad = [r for r in rows if not r["min_area"] > 0.0]
    md += ["", "Every cell has a positive area." if not bad else
           "**Cells with area <= 0:** " + ", ".join(f"{r['airfoil']} {r['level']}" for r in bad), ""]
    if figure:
        af, lv = figure
        md += [f"`mesh.png`: the {af} {lv} mesh, whole and near the section, leading and trailing edges.", ""]
    atomic_write_text(out / "report.md", "\n".join(md))

    if figure:
        m = make_mesh(*figure)
        P = m.points
        loop = np.concatenate([P, P[:1]], axis=0)  # close the i lines
        segs = [loop[:, j] for j in range(P.shape[1])] + [P[i] for i in range(P.shape[0])]
        fig, ax = plt.subplots(2, 2, figsize=(10, 8))
        views = [("whole domain", (-110, 110), (-110, 110)), ("near the section", (-0.4, 1.4), (-0.7, 0.7)),
                 ("leading edge", (-0.03, 0.05), (-0.04, 0.04)), ("trailing edge", (0.96, 1.04), (-0.04, 0.04))]
        for a_, (title, xl, yl) in zip(ax.flat, views):
            a_.add_collection(LineCollection(segs, linewidths=0.3, colors="k"))
            a_.plot(P[:, 0, 0], P[:, 0, 1], "C3", lw=0.8)
            a_.set_xlim(*xl)
            a_.set_ylim(*yl)
            a_.set_aspect("equal")
            a_.set_title(title, fontsize=9)
        _save_figure(fig, out / "mesh.png", f"euler2d O-grid, {figure[0]} {figure[1]} ({m.ni} x {m.nj} cells)",
                     command, commit)
    return rows


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    prog = "python -m benchsuite_plugins.flow.euler2d.validation"
    cmd = (prog + " " + " ".join(shlex.quote(x) for x in argv)).strip()
    if argv[:1] == ["steady"]:
        p = argparse.ArgumentParser(prog=prog + " steady", description="euler2d: grid and far-field convergence "
                                    "of the transonic NACA 0012")
        p.add_argument("--levels", default="coarse,medium,fine")
        p.add_argument("--far-fields", default="25,50,100,200,400", help="far-field radii in chords")
        p.add_argument("--far-level", default="coarse")
        p.add_argument("--out", default=STEADY_OUT)
        a = p.parse_args(argv[1:])
        levels = [x for x in a.levels.split(",") if x.strip()]
        radii = [float(x) for x in a.far_fields.split(",") if x.strip()]
        s = steady_report(a.out, levels, radii, a.far_level, command=cmd,
                          progress=lambda q: print(f"{q.level}, far field {q.far_field:g}: cl {q.cl:.5f}, cd {q.cd:.6f} "
                                                   f"({q.wall_time_s:.0f} s)", file=sys.stderr, flush=True))
        print(json.dumps({k: v for k, v in s.items() if k not in ("grid", "far_field")}, indent=1))
        return 0
    if argv[:1] == ["dip"]:
        p = argparse.ArgumentParser(prog=prog + " dip", description="euler2d: the flutter boundary against the "
                                    "Mach number (one flutter search per Mach number)")
        p.add_argument("--machs", default="0.7,0.75,0.8,0.825,0.85,0.875,0.9")
        p.add_argument("--case", default="isogai-a")
        p.add_argument("--scheme", default="hlm4")
        p.add_argument("--n-per-period", type=int, default=40)
        p.add_argument("--xtol", type=float, default=1e-3, help="relative tolerance of each flutter search's root")
        p.add_argument("--start", type=float, default=None, help="the first search's starting V* (default: the case's reference)")
        p.add_argument("--out", default=None, help="default: reports/<case>/euler2d/transonic-dip")
        a = p.parse_args(argv[1:])
        out = a.out or f"reports/{Path(a.case).stem}/euler2d/transonic-dip"

        def said(pt):
            print(f"M {pt['mach']:g}: V_f* {pt['flutter_speed_index']}, omega_f {pt['flutter_frequency']}, {pt['status']}, "
                  f"{len(pt['runs'])} runs, {pt['wall_time_s']:.0f} s{' (reused)' if pt['reused'] else ''}",
                  file=sys.stderr, flush=True)

        pts = transonic_dip([float(x) for x in a.machs.split(",") if x.strip()], a.case, a.scheme, a.n_per_period,
                            xtol=a.xtol, start=a.start, out=out, command=cmd, progress=said)
        print(json.dumps([{k: p[k] for k in ("mach", "flutter_speed_index", "flutter_frequency", "status")} for p in pts],
                         indent=1))
        return 0
    if argv[:1] == ["mesh"]:
        p = argparse.ArgumentParser(prog=prog + " mesh", description="euler2d: quality of the generated meshes")
        p.add_argument("--airfoils", default="naca0012,naca64a010")
        p.add_argument("--levels", default="coarse,medium,fine")
        p.add_argument("--out", default=MESH_OUT)
        a = p.parse_args(argv[1:])
        rows = mesh_report(a.out, [x for x in a.airfoils.split(",") if x.strip()],
                           [x for x in a.levels.split(",") if x.strip()], command=cmd)
        print(json.dumps([{k: v for k, v in r.items() if k != "where"} for r in rows], indent=1))
        return 0
    if argv[:1] == ["ct5"]:
        p = argparse.ArgumentParser(prog=prog + " ct5", description="euler2d: the AGARD CT5 pitching loops")
        p.add_argument("--steps-per-cycle", type=int, default=48)
        p.add_argument("--cycles", type=int, default=3)
        p.add_argument("--out", default=CT5_OUT)
        p.add_argument("--sensitivity", action="store_true",
                       help="also run with twice the steps a cycle and on the next finer mesh, and tabulate the changes")
        a = p.parse_args(argv[1:])
        r = ct5_report(a.out, a.steps_per_cycle, a.cycles, command=cmd, sensitivity=a.sensitivity,
                       progress=lambda c, n: print(f"cycle {c} of {n}", file=sys.stderr, flush=True))
        print(json.dumps(dict(cl1_per_rad=abs(r.cl1), cl1_phase_deg=float(np.degrees(np.angle(r.cl1))),
                              cm1_per_rad=abs(r.cm1), cm1_phase_deg=float(np.degrees(np.angle(r.cm1))),
                              cl_mean=r.cl_mean, cm_mean=r.cm_mean, pseudo_per_step=r.pseudo_per_step,
                              wall_time_s=r.wall_time_s, out=a.out), indent=1))
        return 0
    p = argparse.ArgumentParser(prog=prog, description="euler2d: pitch and plunge responses below, at and above "
                                "flutter (or, as `ct5`, the AGARD CT5 pitching loops)")
    p.add_argument("--case", default="isogai-a")
    p.add_argument("--vstar", default="0.75,0.81,0.87", help="comma-separated flutter speed indices")
    p.add_argument("--scheme", default="hlm4")
    p.add_argument("--n-per-period", type=int, default=40)
    p.add_argument("--periods", type=float, default=10.0)
    p.add_argument("--out", default=DEFAULT_OUT)
    a = p.parse_args(argv)
    vstars = [float(x) for x in a.vstar.split(",") if x.strip()]

    def report(v, r):
        print(f"V* = {v:g}: {r.status}, {len(r.t) - 1} steps, {r.wall_time_s:.0f} s", file=sys.stderr, flush=True)

    s = responses_vs_vstar(a.case, vstars, a.scheme, a.n_per_period, a.periods, a.out, command=cmd,
                           progress=report)
    print(json.dumps(s, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
