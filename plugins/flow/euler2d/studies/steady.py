"""The ``euler2d-steady`` study: grid and far-field convergence of the transonic NACA 0012.

AGARD-AR-211 case 1 (:data:`NACA0012_TRANSONIC`) converged on the three mesh levels at the default
100-chord far field, and on one level with the far field at several radii; each steady state is a
stored unit (kind ``steady``; the solver also caches the state itself on disk).  Writes
``report.md``, ``points.csv``, ``convergence.png`` and ``summary.json``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

from benchsuite.api import Setting
from benchsuite.convergence import difference_order
from benchsuite.study import Study, StudyContext
from benchsuite_plugins.flow.euler2d.studies.report_helpers import floats, names, pyplot, seconds

__all__ = ["LEVEL_SPACING", "NACA0012_TRANSONIC", "STUDY", "SteadyPoint", "far_field_extrapolation", "run",
           "steady_solution", "steady_unit_config"]

# AGARD-AR-211 case 1 and its grid-converged Euler values (Vassberg & Jameson, J. Aircraft 47(4), 2010:
# O-meshes up to 4096 x 4096 cells reaching about 150 chords; the values the slow tests take)
NACA0012_TRANSONIC = dict(airfoil="naca0012", mach=0.8, alpha_deg=1.25, cl=0.3513, cd=0.02257,
                          source="Vassberg & Jameson, J. Aircraft 47(4) 2010 (AGARD-AR-211 case 1)")
LEVEL_SPACING = {"coarse": 1.0, "medium": 0.5, "fine": 0.25}  # each level halves every spacing (mesh notes)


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
    cached: bool  # loaded from the solver's disk cache when the unit was computed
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


def steady_unit_config(level: str, far_field: float) -> dict:
    """What a steady state of :data:`NACA0012_TRANSONIC` depends on: the flow, the mesh, every solver setting."""
    from benchsuite.api import keyed_settings
    from benchsuite_plugins.flow.euler2d.solver import SCHEME_VERSION, Euler2D

    flow = {k: NACA0012_TRANSONIC[k] for k in ("airfoil", "mach", "alpha_deg")}
    settings = keyed_settings("euler2d", Euler2D.settings_spec, dict(mesh=level, alpha0=flow["alpha_deg"]))
    return dict(flow=flow, level=level, far_field=float(far_field), settings=settings, version=SCHEME_VERSION)


def far_field_extrapolation(R1: float, f1: float, R2: float, f2: float) -> float:
    """The value at an infinitely distant boundary from two radii, for an error in :math:`1/R`.

    Notes
    -----
    With :math:`f = f_\\infty - b / R`, the far-field truncation of a lifting section whose boundary
    imposes the free stream without the circulation's point-vortex correction (its induced velocity
    :math:`\\Gamma / 2 \\pi R` is what the boundary leaves out; Thomas & Salas, AIAA J. 24(7), 1986):

    .. math:: f_\\infty = \\frac{R_2 f_2 - R_1 f_1}{R_2 - R_1}
    """
    return (R2 * f2 - R1 * f1) / (R2 - R1)


def _point(ctx: StudyContext, level: str, far_field: float | None) -> SteadyPoint:
    """One steady state through the study's store (``far_field`` None: the level's own)."""
    from benchsuite_plugins.flow.euler2d.mesh import LEVELS

    R = LEVELS[level].far_field if far_field is None else float(far_field)
    rec = ctx.unit("steady", steady_unit_config(level, R), lambda: _plain(steady_solution(level, far_field)))
    q = SteadyPoint(**{k: rec[k] for k in SteadyPoint.__dataclass_fields__})
    q.wall_time_s = math.nan if q.wall_time_s is None else q.wall_time_s
    ctx.progress(f"{q.level}, far field {q.far_field:g}: cl {q.cl:.5f}, cd {q.cd:.6f}{' (stored)' if rec['reused'] else ''}")
    return q


def _plain(q: SteadyPoint) -> dict:
    """A steady point as a unit's result (an unknown wall time as ``None``: the store keeps no NaN)."""
    d = asdict(q)
    d["wall_time_s"] = None if not math.isfinite(q.wall_time_s) else q.wall_time_s
    return d


def run(ctx: StudyContext) -> dict:
    """The grid and far-field convergence: ``report.md``, ``points.csv``, ``convergence.png``, ``summary.json``."""
    o = ctx.options
    levels, radii, far_level = names(o["levels"], "levels"), floats(o["far_fields"], "far_fields"), o["far_level"]
    ref = NACA0012_TRANSONIC
    grid = [_point(ctx, lv, None) for lv in levels]
    far = [_point(ctx, far_level, R) for R in radii]
    rows = ["kind,level,far_field,cells,cl,cd,cm,iterations,cached,wall_time_s"]
    for kind, pts in (("grid", grid), ("far_field", far)):
        rows += [f"{kind},{q.level},{q.far_field:g},{q.cells},{q.cl:.10g},{q.cd:.10g},{q.cm:.10g},{q.iterations},"
                 f"{int(q.cached)},{q.wall_time_s:.1f}" for q in pts]
    ctx.write_text("points.csv", "\n".join(rows) + "\n")

    def rel(x, r):
        return f"{x / r - 1:+.2%}"

    summary = dict(command=ctx.command, commit=ctx.commit, grid=[vars(q) for q in grid], far_field=[vars(q) for q in far])
    md = [*ctx.header("Transonic NACA 0012 (M 0.8, 1.25 deg) on `euler2d`: grid and far-field convergence")]
    md += [f"- Reference: cl = {ref['cl']}, cd = {ref['cd']}, {ref['source']}: grid-converged Euler values "
           "on O-meshes reaching about 150 chords",
           "- Steady states converged to a residual drop of 1e-6 (the solver's `steady_drop`), each a unit under "
           "`units/steady/` (and cached by the solver under `$BENCHSUITE_CACHE_DIR/euler2d`; `cached`: loaded from "
           "that cache, not iterated, when the unit was computed; `s`: the wall time of its steady iterations "
           "when they ran, — where the cached state predates that record)", ""]
    md += ["## Grid convergence (far field at 100 chords)", "",
           "| level | cells | cl | cd | cm (c/4) | cl vs ref | cd vs ref | iterations | s |", "|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {q.level} | {q.cells} | {q.cl:.5f} | {q.cd:.6f} | {q.cm:+.5f} | {rel(q.cl, ref['cl'])} | {rel(q.cd, ref['cd'])} "
           f"| {q.iterations}{' (cached)' if q.cached else ''} | {seconds(q.wall_time_s)} |" for q in grid]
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
               "`benchsuite.convergence.difference_order`): " + "; ".join(lines) + "."]
    md += ["", f"## Far-field convergence ({far_level} mesh, the same {far[0].cells if far else ''} cells, "
           "the layers stretched to reach the boundary)", "",
           "| far field (chords) | cl | cd | cm (c/4) | cl vs ref | cd vs ref | cl change | cd change | iterations | s |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for k, q in enumerate(far):
        dcl = f"{q.cl - far[k - 1].cl:+.5f}" if k else "—"
        dcd = f"{q.cd - far[k - 1].cd:+.6f}" if k else "—"
        md.append(f"| {q.far_field:g} | {q.cl:.5f} | {q.cd:.6f} | {q.cm:+.5f} | {rel(q.cl, ref['cl'])} | "
                  f"{rel(q.cd, ref['cd'])} | {dcl} | {dcd} | {q.iterations}{' (cached)' if q.cached else ''} | "
                  f"{seconds(q.wall_time_s)} |")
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
    ctx.write_text("report.md", "\n".join(md))
    _convergence_figure(ctx, grid, far, far_level, summary)
    ctx.write_text("summary.json", json.dumps(summary, indent=1) + "\n")
    return {k: v for k, v in summary.items() if k not in ("grid", "far_field")}


def _convergence_figure(ctx: StudyContext, grid: list[SteadyPoint], far: list[SteadyPoint], far_level: str,
                        summary: dict) -> None:
    """``convergence.png``: cl and cd against 1/R (far field) and against the relative spacing (grid levels)."""
    ref = NACA0012_TRANSONIC
    plt = pyplot()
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
    ctx.save_figure(fig, "convergence.png", "NACA 0012, M 0.8, 1.25 deg on euler2d: far-field (top) and grid "
                    "(bottom) convergence")


STUDY = Study(
    name="euler2d-steady", description="transonic NACA 0012 on euler2d: grid and far-field convergence",
    run=run, out="naca0012-steady/euler2d", solver="euler2d",
    cost="about 15 min with the fine level",
    options={"levels": Setting("coarse,medium,fine", "comma-separated mesh levels of the grid convergence"),
             "far_fields": Setting("25,50,100,200,400", "comma-separated far-field radii, chords"),
             "far_level": Setting("coarse", "mesh level of the far-field convergence")})
