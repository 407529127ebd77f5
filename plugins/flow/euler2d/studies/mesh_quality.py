"""The ``euler2d-mesh`` study: the quality of the generated O-grids.

For each section and level, :func:`~benchsuite_plugins.flow.euler2d.mesh.mesh_quality` and where its
extremes lie (:func:`~benchsuite_plugins.flow.euler2d.mesh.quality_extremes`), one stored unit each
(kind ``mesh-quality``), tabulated in ``report.md`` and ``quality.csv``, with a figure of one mesh
(``mesh.png``, generated again for the figure: a coarse mesh takes a fraction of a second).
"""

from __future__ import annotations

import math

import numpy as np

from benchsuite.api import Setting
from benchsuite.study import Study, StudyContext
from benchsuite_plugins.flow.euler2d.studies.report_helpers import names, pyplot

__all__ = ["STUDY", "mesh_quality_unit", "run"]

QUALITY_KEYS = ["n_cells", "wall_spacing", "min_area", "max_skewness", "max_wall_skewness", "max_aspect_ratio",
                "max_area_ratio", "max_area_ratio_i", "far_field_distance"]


def _skew_deg(cos: float) -> float:
    """A cell's skewness as its edges' departure from a right angle, degrees, from ``|cos|`` of their angle."""
    return 90.0 - math.degrees(math.acos(min(max(cos, 0.0), 1.0)))


def mesh_quality_unit(airfoil: str, level: str) -> dict:
    """The quality of one generated mesh and where its extremes lie (plain numbers, for the store)."""
    from benchsuite_plugins.flow.euler2d.mesh import make_mesh, mesh_quality, quality_extremes

    m = make_mesh(airfoil, level)
    q = {k: (int(v) if k == "n_cells" else float(v)) for k, v in mesh_quality(m).items()}
    where = {k: [int(i), int(j), float(x), float(y)] for k, (i, j, x, y) in quality_extremes(m).items()}
    return dict(airfoil=airfoil, level=level, ni=int(m.ni), nj=int(m.nj), **q, where=where)


def run(ctx: StudyContext) -> dict:
    """Tabulate each mesh's quality (``report.md``, ``quality.csv``) and draw one (``mesh.png``)."""
    from benchsuite_plugins.flow.euler2d.solver import SCHEME_VERSION

    o = ctx.options
    airfoils, levels = names(o["airfoils"], "airfoils"), names(o["levels"], "levels")
    figure = tuple(names(o["figure"], "figure")) if str(o["figure"]).strip() else ()
    rows = []
    for af in airfoils:
        for lv in levels:
            rows.append(ctx.unit("mesh-quality", dict(airfoil=af, level=lv, version=SCHEME_VERSION),
                                 lambda af=af, lv=lv: mesh_quality_unit(af, lv)))
            ctx.progress(f"{af} {lv}: {rows[-1]['n_cells']} cells{' (stored)' if rows[-1]['reused'] else ''}")
    csv = ["airfoil,level,ni,nj," + ",".join(QUALITY_KEYS)]
    csv += [f"{r['airfoil']},{r['level']},{r['ni']},{r['nj']}," + ",".join(f"{r[k]:.10g}" for k in QUALITY_KEYS)
            for r in rows]
    ctx.write_text("quality.csv", "\n".join(csv) + "\n")

    def at(r, name):
        i, j, x, y = r["where"][name]
        return f"({i}, {j}) at ({x:.4g}, {y:.3g})"

    md = [*ctx.header("The `euler2d` O-grids: quality of the generated meshes"),
          "- Generator: `benchsuite_plugins.flow.euler2d.mesh.make_mesh` (layers marched out along smoothed "
          "normals with geometric spacing, blended into a circle of 100 chords; the module notes); no mesh file "
          "is read or stored; each mesh's figures are a unit under `units/mesh-quality/`", "",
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
        md += [f"`mesh.png`: the {figure[0]} {figure[1]} mesh, whole and near the section, leading and trailing edges.", ""]
    ctx.write_text("report.md", "\n".join(md))
    if figure:
        _mesh_figure(ctx, *figure)
    return {"meshes": [{k: v for k, v in r.items() if k not in ("where", "reused")} for r in rows],
            "cells_with_nonpositive_area": len(bad)}


def _mesh_figure(ctx: StudyContext, airfoil: str, level: str) -> None:
    """``mesh.png``: one mesh whole, near the section, and at its leading and trailing edges."""
    from matplotlib.collections import LineCollection

    from benchsuite_plugins.flow.euler2d.mesh import make_mesh

    plt = pyplot()
    m = make_mesh(airfoil, level)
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
    ctx.save_figure(fig, "mesh.png", f"euler2d O-grid, {airfoil} {level} ({m.ni} x {m.nj} cells)")


STUDY = Study(
    name="euler2d-mesh", description="quality of the generated euler2d O-grids, and a figure of one",
    run=run, out="meshes/euler2d", solver="euler2d", cost="a few seconds",
    options={"airfoils": Setting("naca0012,naca64a010", "comma-separated sections"),
             "levels": Setting("coarse,medium,fine", "comma-separated mesh levels"),
             "figure": Setting("naca64a010,coarse", "section,level of the figure (empty: none)")})
