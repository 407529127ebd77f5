"""The ``euler3d-lift`` study: the wing's steady lift slope on the grid levels, against lifting-surface theory.

For each grid level, the steady state at a small incidence (a stored unit of kind ``steady-lift-3d``:
cl, cd, iterations, wall time), its lift slope ``cl / alpha`` (the section is symmetric: no lift at
zero incidence, checked by the fast tests), the change from the next coarser level, and the
DATCOM / Helmbold-Diederich lifting-surface slope of the planform (USAF DATCOM sec. 4.1.3.2;
Polhamus, NACA TN 1862, 1949),

.. math::
    C_{L\\alpha} = \\frac{2 \\pi A}{2 + \\sqrt{A^2 \\beta^2 (1 + \\tan^2 \\Lambda_{c/2} / \\beta^2) + 4}},

``A`` the full span's aspect ratio, :math:`\\Lambda_{c/2}` the half-chord sweep, :math:`\\beta^2 = 1 - M^2`,
the section's slope taken as the thin section's :math:`2\\pi/\\beta` (``kappa = 1``): a subsonic
reference good to a few per cent for thin wings, not a transonic one.  Writes ``lift.md`` and
``lift.csv``.
"""

from __future__ import annotations

import math
import time

from benchsuite.api import Setting
from benchsuite.errors import SettingsError
from benchsuite.study import Study, StudyContext

__all__ = ["STUDY", "lifting_surface_slope", "run"]

VERSION = "euler3d-lift-1"


def lifting_surface_slope(planform, mach: float) -> float:
    """The DATCOM lift-curve slope of the full wing, per radian (module notes)."""
    if not 0.0 <= mach < 1.0:
        raise SettingsError(f"lifting-surface theory: subsonic Mach numbers only, got {mach:g}")
    A = (2.0 * planform.semispan) ** 2 / (planform.semispan * (planform.root_chord + planform.tip_chord))
    tan_half = math.tan(math.radians(planform.sweep_quarter_chord_deg)) \
        - (planform.root_chord - planform.tip_chord) / (4.0 * planform.semispan)
    beta2 = 1.0 - mach * mach
    return 2.0 * math.pi * A / (2.0 + math.sqrt(A * A * beta2 * (1.0 + tan_half**2 / beta2) + 4.0))


def _unit_config(case, level: str, mach: float, alpha: float) -> dict:
    from benchsuite.api import keyed_settings
    from benchsuite_plugins.flow.euler3d.solver import SCHEME_VERSION, Euler3D

    settings = keyed_settings("euler3d", Euler3D.settings_spec, {**case.solver_settings.get("euler3d", {}), "mesh": level, "alpha0": alpha})
    settings.pop("steady_cache", None)
    return dict(case=case.name, mach=float(mach), alpha=float(alpha), level=level, settings=settings,
                version=f"{SCHEME_VERSION}/{VERSION}")


def _steady(case, level: str, mach: float, alpha: float) -> dict:
    from benchsuite.simulate import make_solver

    t0 = time.perf_counter()
    sol = make_solver(case, "euler3d", dict(mesh=level, alpha0=alpha), mach=mach)
    info = sol.steady_info
    return dict(level=level, cells=int(sol.mesh.n_cells), cl=float(info["cl"]), cd=float(info["cd"]),
                iterations=int(info.get("iterations", 0)), residual_drop=float(info.get("residual_drop", math.nan)),
                cached=bool(info.get("cached")), wall_time_s=time.perf_counter() - t0)


def run(ctx: StudyContext) -> dict:
    from benchsuite.simulate import resolve_case
    from benchsuite_plugins.flow.euler3d.geometry import AGARD_445_6

    o = ctx.options
    case = resolve_case(o["case"])
    mach, alpha = float(o["mach"]), float(o["alpha"])
    if not alpha:
        raise SettingsError("option 'alpha': a lift slope needs a non-zero incidence")
    levels = [x.strip() for x in str(o["levels"]).split(",") if x.strip()]
    if not levels:
        raise SettingsError(f"option 'levels': expected a comma-separated list, got {o['levels']!r}")
    rows = []
    for lv in levels:
        rec = ctx.unit("steady-lift-3d", _unit_config(case, lv, mach, alpha), lambda lv=lv: _steady(case, lv, mach, alpha))
        rows.append(rec)
        ctx.progress(f"{lv}: cl {rec['cl']:.5f}{' (stored)' if rec['reused'] else ''}")
    ref = lifting_surface_slope(AGARD_445_6, mach)
    a = math.radians(alpha)
    csv = ["level,cells,cl,cd,lift_slope_per_rad,vs_lifting_surface,iterations,wall_time_s"]
    md = [*ctx.header(f"{case.name} on `euler3d`: the steady lift slope on the grid levels"),
          f"- Condition: M {mach:g}, alpha {alpha:g} deg; the lift on the half wing's planform area "
          f"(b (c_r + c_t) / 2); each level a unit under `units/steady-lift-3d/`", "",
          f"Lifting-surface theory (DATCOM / Helmbold-Diederich, module notes of "
          f"`benchsuite_plugins.flow.euler3d.studies.lift`): CL_alpha = {ref:.4f} per radian, cl = {ref * a:.5f} "
          f"at {alpha:g} deg, a subsonic thin-wing reference good to a few per cent.", "",
          "| level | cells | cl | cd | CL_alpha (1/rad) | vs theory | change from the coarser level | iterations | "
          "wall time (s) |", "|---|---|---|---|---|---|---|---|---|"]
    prev = None
    for r in rows:
        slope = r["cl"] / a
        change = "—" if prev is None else f"{slope / prev - 1:+.2%}"
        md.append(f"| {r['level']} | {r['cells']:,} | {r['cl']:.5f} | {r['cd']:.5f} | {slope:.4f} | {slope / ref - 1:+.2%} "
                  f"| {change} | {r['iterations']} | {r['wall_time_s']:.0f} |")
        csv.append(f"{r['level']},{r['cells']},{r['cl']:.8g},{r['cd']:.8g},{slope:.8g},{slope / ref - 1:.6g},"
                   f"{r['iterations']},{r['wall_time_s']:.4g}")
        prev = slope
    md.append("")
    ctx.write_text("lift.md", "\n".join(md))
    ctx.write_text("lift.csv", "\n".join(csv) + "\n")
    return dict(lifting_surface_slope=ref, levels=[dict(level=r["level"], cl=r["cl"], slope=r["cl"] / a) for r in rows])


STUDY = Study(
    name="euler3d-lift", description="the wing's steady lift slope on euler3d's grid levels, beside lifting-surface theory",
    run=run, out="agard445.6/euler3d", solver="euler3d", cost="3 min (coarse); the medium level, an estimate: half an hour",
    options={"case": Setting("agard445.6", "case name or TOML path"),
             "mach": Setting(0.5, "free-stream Mach number (subsonic: the reference is lifting-surface theory)"),
             "alpha": Setting(1.0, "incidence, degrees"),
             "levels": Setting("coarse,medium", "comma-separated grid levels")})
