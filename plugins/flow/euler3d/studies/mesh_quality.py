"""The ``euler3d-mesh`` study: the quality of the generated O-H grids around the wing.

For each level, :func:`~benchsuite_plugins.flow.euler3d.quality.mesh_quality` and where its extremes
lie (:func:`~benchsuite_plugins.flow.euler3d.quality.quality_extremes`), one stored unit each (kind
``mesh-quality-3d``), tabulated in ``report.md`` and ``quality.csv``, with a figure of one level's
surface, a span station's cut and the closed tip (``mesh.png``, the grid generated again for it).
"""

from __future__ import annotations

import math
import time

from benchsuite.api import Setting
from benchsuite.errors import SettingsError
from benchsuite.study import Study, StudyContext

__all__ = ["STUDY", "mesh_quality_unit", "run"]

VERSION = "oh-grid-1"  # a label of the generator in the units' configurations
KEYS = ["n_cells", "wall_spacing", "min_wall_spacing", "min_volume", "max_skewness", "max_skewness_ij",
        "max_wall_skewness_ij", "max_aspect_ratio", "max_volume_ratio_i", "max_volume_ratio_j", "max_volume_ratio_k",
        "far_field_distance", "coordinate_bytes"]


def _levels(text: str) -> list[str]:
    out = [x.strip() for x in str(text).split(",") if x.strip()]
    if not out:
        raise SettingsError(f"option 'levels': expected a comma-separated list, got {text!r}")
    return out


def _skew_deg(cos: float) -> float:
    """Skewness as the edges' departure from a right angle, degrees, from ``|cos|`` of their angle."""
    return 90.0 - math.degrees(math.acos(min(max(cos, 0.0), 1.0)))


def mesh_quality_unit(level: str) -> dict:
    """The quality of one generated grid, where its extremes lie and what it took (plain numbers)."""
    from benchsuite_plugins.flow.euler3d.mesh import make_mesh
    from benchsuite_plugins.flow.euler3d.quality import mesh_quality, quality_extremes, quality_fields

    t0 = time.perf_counter()
    m = make_mesh(level)
    built = time.perf_counter() - t0
    fields = quality_fields(m)
    q = {k: (int(v) if k in ("n_cells", "coordinate_bytes") else float(v)) for k, v in mesh_quality(m, fields).items()}
    where = {k: [int(v) for v in e[:3]] + [float(v) for v in e[3:]] for k, e in quality_extremes(m, fields).items()}
    return dict(level=level, ni=int(m.ni), nj=int(m.nj), nk=int(m.nk), k_tip=int(m.k_tip), k_wing=int(m.k_wing),
                **q, where=where, build_s=built)


def run(ctx: StudyContext) -> dict:
    """Tabulate each level's quality (``report.md``, ``quality.csv``) and draw one (``mesh.png``)."""
    from benchsuite_plugins.flow.euler3d.mesh import make_mesh
    from benchsuite_plugins.flow.euler3d.quality import mesh_figure

    levels = _levels(ctx.options["levels"])
    rows = []
    for lv in levels:
        rows.append(ctx.unit("mesh-quality-3d", dict(level=lv, version=VERSION), lambda lv=lv: mesh_quality_unit(lv)))
        ctx.progress(f"{lv}: {rows[-1]['n_cells']} cells{' (stored)' if rows[-1]['reused'] else ''}")
    csv = ["level,ni,nj,nk," + ",".join(KEYS)]
    csv += [f"{r['level']},{r['ni']},{r['nj']},{r['nk']}," + ",".join(f"{r[k]:.10g}" for k in KEYS) for r in rows]
    ctx.write_text("quality.csv", "\n".join(csv) + "\n")

    def at(r, name):
        i, j, k, x, y, z = r["where"][name]
        return f"({i}, {j}, {k}) at ({x:.3g}, {y:.3g}, {z:.3g})"

    md = [*ctx.header("The `euler3d` O-H grids around the AGARD 445.6 wing: quality of the generated grids"),
          "- Generator: `benchsuite_plugins.flow.euler3d.mesh.make_mesh` (O-grids of each span station blended "
          "into an ellipse 12 root chords out, the section collapsing to zero thickness over the closed tip and a "
          "cut beyond it, a spanwise far field 12 root chords past the tip); no grid file is read or stored; each "
          "level's figures are a unit under `units/mesh-quality-3d/`", "",
          "Lengths in root chords (0.5587 m). Skewness is the departure of a cell's mean edges from a right angle, "
          "the largest over the three pairs (the `i`-`k` pair carries the 45 deg sweep of the streamwise span "
          "stations) and in the section (`i`-`j`, euler2d's measure), over all cells and in the wall layer; the "
          "aspect ratio that of the longest mean edge to the shortest; the volume ratios compare a cell with its "
          "neighbour in `i`, `j` and `k`; the wall spacing is the wall cells' mean `j` edge; the far field the "
          "smallest distance from the wall to the outer faces. Memory: the node coordinates alone; the solver's "
          "fields add 917 bytes a cell (summed over the kernels' fields by the benchmark tests/benchmarks/test_euler3d_bench.py), so about 6.2 GB on the fine "
          "level, and each checkpoint of a predictor-corrector scheme 47 doubles a cell more.", "",
          "| level | cells | wall spacing (mean, min) | min volume | max skewness (deg): all, section, wall | "
          "max aspect ratio | max volume ratio i, j, k | far field | coordinates | built in |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['level']} | {r['ni']} x {r['nj']} x {r['nk']} = {r['n_cells']:,} | "
                  f"{r['wall_spacing']:.2e}, {r['min_wall_spacing']:.2e} | {r['min_volume']:.2e} | "
                  f"{_skew_deg(r['max_skewness']):.1f}, {_skew_deg(r['max_skewness_ij']):.1f}, "
                  f"{_skew_deg(r['max_wall_skewness_ij']):.1f} | {r['max_aspect_ratio']:.0f} | "
                  f"{r['max_volume_ratio_i']:.2f}, {r['max_volume_ratio_j']:.2f}, {r['max_volume_ratio_k']:.2f} | "
                  f"{r['far_field_distance']:.1f} | {r['coordinate_bytes'] / 2**20:.1f} MiB | {r['build_s']:.1f} s |")
    md += ["", "Where the extremes lie (cell `(i, j, k)`: `i` from the trailing edge over the upper surface, `j` "
           "from the wall, `k` from the root; its centre in root chords, the root leading edge at the origin):", "",
           "| level | min volume | max skewness | max aspect ratio | max volume ratio i | j | k |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['level']} | " + " | ".join(at(r, n) for n in (
            "min_volume", "max_skewness", "max_aspect_ratio", "max_volume_ratio_i", "max_volume_ratio_j",
            "max_volume_ratio_k")) + " |")
    bad = [r for r in rows if not r["min_volume"] > 0.0]
    md += ["", "Every cell has a positive volume." if not bad else
           "**Cells with volume <= 0:** " + ", ".join(r["level"] for r in bad), ""]
    figure = str(ctx.options["figure"]).strip()
    if figure:
        md += [f"`mesh.png`: the {figure} grid: the upper surface seen from above with the closed tip, the "
               "mid-span station's cut near the section and whole, and the mid-chord spanwise cut at the tip.", ""]
    ctx.write_text("report.md", "\n".join(md))
    if figure:
        m = make_mesh(figure)
        ctx.save_figure(mesh_figure(m), "mesh.png", f"euler3d O-H grid, {figure} ({m.ni} x {m.nj} x {m.nk} cells)")
    return {"grids": [{k: v for k, v in r.items() if k not in ("where", "reused")} for r in rows],
            "cells_with_nonpositive_volume": len(bad)}


STUDY = Study(
    name="euler3d-mesh", description="quality of the generated euler3d O-H grids around the wing, and a figure",
    run=run, out="meshes/euler3d", solver="euler3d", cost="2 min with the fine level, 1.7 GB peak",
    options={"levels": Setting("coarse,medium,fine", "comma-separated grid levels"),
             "figure": Setting("coarse", "level of the figure (empty: none)")})
