"""The ``euler3d-boundary`` study: the wing's flutter boundary across the experiment's Mach numbers (the paper's Fig. 8).

One flutter search per Mach number (:func:`benchsuite.boundary.search_boundary`, the framework's one
search), each at its own mass ratio from the case's ``[published]`` table (option ``mass_ratio``:
``published``; ``case``: the case's one), each a stored unit (kind ``flutter``) reused by a later run
with the same configuration and started from the root of the nearest Mach number already found, so
the default order (0.901 outwards) continues each search from its neighbour's root.  The time step is
the case's reference flutter period over ``n_per_period``, or over a point's own N (option ``n_at``):
at M 0.499 the wing is the lightest against its air (mu 33.5, a quarter of M 0.901's 143.9), the
coupling the strongest, and HLM4 at N = 50 diverged there at V* 0.4585 with a mode at 8.3 omega_alpha
(no structural mode's frequency: a numerical one, stored under ``units/flutter-run/``), so that point
takes N = 100.  Writes ``boundary.md``,
``boundary.csv`` and ``boundary.png``: V*_f and omega_f / omega_alpha beside the experiment's (Yates
1987), their differences, and the flutter point in metres per second and hertz.

A search takes some three to six runs of ``periods`` reference periods (measured: 791 s a run of 8
periods at N = 50 on the coarse mesh alone on this machine's two cores, the M 0.901 search 3 runs in
2541 s), so a point is one to two hours: run one or two Mach numbers a process (``--set
machs=0.901,0.954``: the stored 0.901 seeds 0.954) and commit the units; a last call with all of them
only writes the report.  ``--set mesh=medium`` searches on another mesh level (some eight times the
cost a run) and writes ``medium/boundary.*`` beside the coarse report, from the same unit store.

The modes' natural frequencies are the data's own (option ``frequencies``: ``data``, its finite-element
stiffnesses: 9.54, 40.35, 50.22, 97.67 Hz), or a set the case's ``[published.natural_frequencies_hz]``
table names, with the data's mode shapes and modal masses: ``measured`` (Yates 1987's ground vibration test: 9.60, 38.10,
50.70, 98.50 Hz) or ``yates-fe`` (Yates' finite-element model, the set most published computations
use: 9.599, 38.165, 48.348, 91.545 Hz), each mode's stiffness then ``m_i omega_i^2``.  The data's first
torsion is 5.9 % stiffer than the tested wing's, and V* is normalised by the measured torsion
frequency (omega_alpha = 239.3 rad/s), so the choice moves V*_f and omega_f / omega_alpha; another
set's report goes to ``<set>-frequencies/boundary.*`` (after a mesh level's folder).
"""

from __future__ import annotations

import math

from benchsuite.api import Setting
from benchsuite.errors import SettingsError
from benchsuite.study import Study, StudyContext, floats

__all__ = ["STUDY", "boundary_config", "boundary_points", "n_at", "run", "with_frequencies",
           "with_mesh"]

VERSION = "euler3d-boundary-1"


def _published(case) -> dict[float, dict]:
    return {round(float(p["mach"]), 3): p for p in case.published.get("flutter_points", [])}


def n_at(text: str) -> dict[float, int]:
    """``"0.499:100"`` as ``{0.499: 100}``: the steps per flutter period of the points that want their own."""
    out = {}
    for item in (t.strip() for t in text.split(",") if t.strip()):
        m, _, n = item.partition(":")
        try:
            out[round(float(m), 3)] = int(n)
        except ValueError:
            raise SettingsError(f"option 'n_at': expected MACH:N pairs, got {item!r}") from None
        if out[round(float(m), 3)] < 1:
            raise SettingsError(f"option 'n_at': N must be positive, got {item!r}")
    return out


def boundary_points(case, machs: list[float], mass_ratio: str, n_per_period_at: dict[float, int] | None = None
                    ) -> list:
    """The :class:`~benchsuite.boundary.BoundaryPoint` of each Mach number: with the published point's
    mass ratio (``published``; a Mach number the table lacks is an error) or the case's (``case``),
    and its own steps per flutter period where ``n_per_period_at`` names them."""
    from benchsuite.boundary import BoundaryPoint

    if mass_ratio not in ("published", "case"):
        raise SettingsError(f"option 'mass_ratio': 'published' or 'case', got {mass_ratio!r}")
    table, own_n = _published(case), n_per_period_at or {}
    out = []
    for M in machs:
        n = own_n.get(round(float(M), 3))
        if mass_ratio == "case":
            out.append(BoundaryPoint(float(M), None, n))
            continue
        p = table.get(round(float(M), 3))
        if p is None:
            raise SettingsError(f"euler3d-boundary: case {case.name!r} publishes no flutter point at M {M:g} "
                                f"(it has {', '.join(f'{m:g}' for m in sorted(table))}); use --set mass_ratio=case")
        out.append(BoundaryPoint(float(M), float(p["mu"]), n))
    return out


def boundary_config(case, point, scheme: str, n_per_period: int, periods: float, xtol: float) -> dict:
    """What one flutter point depends on: the case at the point (its structure with the point's mass
    ratio), the scheme, N (the point's own, else ``n_per_period``), the run length, the root's
    tolerance and every solver setting."""
    from benchsuite.api import keyed_settings
    from benchsuite.boundary import point_case
    from benchsuite_plugins.flow.euler3d.solver import SCHEME_VERSION, Euler3D

    c = point_case(case, point)
    settings = keyed_settings("euler3d", Euler3D.settings_spec, c.solver_settings.get("euler3d", {}))
    return dict(case=c.name, structure=dict(c.structure), mach=float(c.mach), perturbation=dict(c.perturbation),
                flutter_frequency=float(c.flutter_frequency), scheme=scheme,
                n_per_period=int(point.n_per_period or n_per_period),
                periods=float(periods), xtol=float(xtol), settings=settings, version=f"{SCHEME_VERSION}/{VERSION}")


def run(ctx: StudyContext) -> dict:
    """One flutter point per Mach number; ``boundary.md``, ``boundary.csv``, ``boundary.png``."""
    from benchsuite.boundary import search_boundary
    from benchsuite.simulate import resolve_case

    o = ctx.options
    case = resolve_case(o["case"])
    case, prefix = with_mesh(case, o["mesh"])
    case, own = with_frequencies(case, o["frequencies"])
    prefix += own
    scheme, n_per_period, xtol = o["scheme"], int(o["n_per_period"]), float(o["xtol"])
    periods = float(o["periods"] or case.periods)
    points = boundary_points(case, floats(o["machs"], "machs"), o["mass_ratio"], n_at(o["n_at"]))
    recs = search_boundary(ctx, case, "euler3d", points, scheme, n_per_period, periods, xtol, o["start"] or None,
                           lambda p: boundary_config(case, p, scheme, n_per_period, periods, xtol),
                           first_step=float(o["first_step"]))
    rows = _rows(case, recs)
    _write(ctx, case, rows, scheme, n_per_period, periods, xtol, o["mass_ratio"], prefix)
    return {"points": [{k: r[k] for k in ("mach", "mu", "vstar", "frequency", "status")} for r in rows]}


def with_mesh(case, mesh: str):
    """The case on euler3d's mesh level ``mesh`` ('': its own) and the report's folder prefix: '' for the
    case's own level, ``<level>/`` for another, so that a medium-mesh search writes beside the coarse
    report rather than over it (the units stay in one store: the level is in their settings, hence keys)."""
    import dataclasses

    from benchsuite_plugins.flow.euler3d.mesh import LEVELS

    own = case.solver_settings.get("euler3d", {}).get("mesh", "coarse")
    if not mesh or mesh == own:
        return case, ""
    if mesh not in LEVELS:
        raise SettingsError(f"option 'mesh': one of {', '.join(LEVELS)}, got {mesh!r}")
    settings = {**case.solver_settings, "euler3d": {**case.solver_settings.get("euler3d", {}), "mesh": mesh}}
    return dataclasses.replace(case, solver_settings=settings), f"{mesh}/"


def with_frequencies(case, which: str):
    """The case with its modes' natural frequencies from the ``[published]`` set ``which`` names, each
    stiffness ``m_i omega_i^2`` (``data``: the case as it is), and the report's folder prefix
    (``<set>-frequencies/``; '' for the data's).  The mode shapes and modal masses stay the data's; the
    structure's configuration (in every unit's key) then carries the frequencies instead of the
    stiffnesses, so the data's units keep their keys."""
    import dataclasses

    if which == "data":
        return case, ""
    sets = case.published.get("natural_frequencies_hz", {})
    hz, n = sets.get(which), len(case.structure.get("generalized_masses", []))
    if hz is None:
        raise SettingsError(f"option 'frequencies': data or a set case {case.name!r} publishes "
                            f"({', '.join(sets) or 'none'}), got {which!r}")
    if case.structure.get("kind") != "modal" or len(hz) != n:
        raise SettingsError(f"option 'frequencies': set {which!r} has {len(hz)} frequencies for {n} modes")
    structure = {k: v for k, v in case.structure.items() if k != "generalized_stiffnesses"}
    structure["frequencies"] = [2.0 * math.pi * float(f) for f in hz]
    return dataclasses.replace(case, structure=structure), f"{which}-frequencies/"


def _rows(case, recs: list[dict]) -> list[dict]:
    """Each point beside the experiment's, with its dimensional flutter speed and frequency."""
    from benchsuite.boundary import runs_wall_time
    from benchsuite.structure import structure_from_case
    from benchsuite_plugins.flow.euler3d.scaling import WingScaling

    scaling = WingScaling.from_structure(structure_from_case(case),
                                         case.solver_settings.get("euler3d", {}).get("density_basis", "equivalent"))
    table = _published(case)
    rows = []
    for r in sorted(recs, key=lambda r: r["mach"]):
        mu = float(r.get("mu", case.structure["mu"]))
        v, w = r["flutter_speed_index"], r["flutter_frequency"]
        exp = table.get(round(r["mach"], 3), {})
        row = dict(mach=r["mach"], mu=mu, n_per_period=r.get("n_per_period"), vstar=v, frequency=w,
                   status=r["status"], runs=len(r["runs"]),
                   wall_time_s=runs_wall_time(r["runs"]), reused=r.get("reused", False),
                   exp_vstar=exp.get("flutter_speed_index"), exp_frequency=exp.get("frequency_ratio"),
                   exp_mu=exp.get("mu"))
        if v is not None and w is not None:
            dim = scaling.dimensional_flutter(v, w, mu)
            row.update(speed_m_s=dim["speed_m_s"], frequency_hz=dim["frequency_hz"])
        rows.append(row)
    return rows


def _pct(a, b) -> str:
    return "—" if a is None or b is None else f"{100.0 * (a / b - 1.0):+.1f} %"


def _num(x, spec: str) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _write(ctx: StudyContext, case, rows: list[dict], scheme, n_per_period, periods, xtol, mass_ratio,
           prefix: str = "") -> None:
    from benchsuite.structure import structure_from_case

    for r in rows:
        r["n_per_period"] = int(r.get("n_per_period") or n_per_period)
    csv = ["mach,mu,n_per_period,flutter_speed_index,frequency_ratio,speed_m_s,frequency_hz,status,runs,wall_time_s,"
           "experiment_flutter_speed_index,experiment_frequency_ratio"]
    csv += [",".join([f"{r['mach']:g}", f"{r['mu']:g}", str(r["n_per_period"]), _num(r["vstar"], ".6g"),
                      _num(r["frequency"], ".6g"),
                      _num(r.get("speed_m_s"), ".5g"), _num(r.get("frequency_hz"), ".5g"), r["status"],
                      str(r["runs"]), f"{r['wall_time_s']:.0f}", _num(r["exp_vstar"], "g"),
                      _num(r["exp_frequency"], "g")]).replace("—", "") for r in rows]
    ctx.write_text(f"{prefix}boundary.csv", "\n".join(csv) + "\n")
    mesh = case.solver_settings.get("euler3d", {}).get("mesh", "coarse")
    md = [*ctx.header(f"{case.name} on `euler3d`: the flutter boundary across the Mach number"),
          f"- Case: {case.title}",
          f"- Flutter searches (`benchsuite.boundary`, the framework's one search): {scheme}, N = {n_per_period} "
          f"steps per reference flutter period (omega_f / omega_alpha = {case.flutter_frequency:g}; a point's own "
          f"in the N column where it differs), {periods:g} "
          f"periods a run, the root to a relative {xtol:g}; mesh {mesh}; mass ratio "
          + ("each point's published one" if mass_ratio == "published" else f"the case's, {case.structure['mu']:g}"),
          "- The modes' natural frequencies: " + ", ".join(
              f"{w * case.structure['omega_ref'] / (2 * math.pi):.2f}" for w in
              structure_from_case(case).natural_frequencies()) + " Hz (option `frequencies`: "
          + ("the data's own stiffnesses" if "generalized_stiffnesses" in case.structure else "a published set") + ")",
          f"- The experiment: {case.published.get('source', '—')}",
          "- Each point is a unit under `units/flutter/` (reused when its configuration is unchanged), each of its "
          "runs one under `units/flutter-run/`; `s`: the wall time of its runs (one or two processes at a time on "
          "this machine's two cores)", "",
          "| Mach | mu | N | V*_f | experiment | difference | omega_f / omega_alpha | experiment | difference "
          "| U_f (m/s) | f_f (Hz) | status | runs | s |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['mach']:g} | {r['mu']:g} | {r['n_per_period']} | {_num(r['vstar'], '.4f')} | "
                  f"{_num(r['exp_vstar'], '.4f')} | "
                  f"{_pct(r['vstar'], r['exp_vstar'])} | {_num(r['frequency'], '.4f')} | "
                  f"{_num(r['exp_frequency'], '.4f')} | {_pct(r['frequency'], r['exp_frequency'])} | "
                  f"{_num(r.get('speed_m_s'), '.1f')} | {_num(r.get('frequency_hz'), '.2f')} | {r['status']}"
                  f"{' (reused)' if r['reused'] else ''} | {r['runs']} | {r['wall_time_s']:.0f} |")
    found = [r for r in rows if r["vstar"] is not None]
    if found:
        low = min(found, key=lambda r: r["vstar"])
        md += ["", f"The lowest flutter speed index of these points is {low['vstar']:.4f} at M {low['mach']:g}."]
    md += ["", "The paper's Euler solver (Zhang, Jiang & Ye 2007) at M 0.901: V*_f 0.398, omega_f / omega_alpha "
           "0.3912, 7.6 % above the experiment's V*_f. An inviscid solver is expected above the experiment near "
           "M 0.9 and beyond: the Euler equations lack the boundary layer, whose displacement weakens the shock and "
           "moves it forward; how much of a difference is that and how much the grid, the same search on the "
           "medium mesh says.", ""]
    ctx.write_text(f"{prefix}boundary.md", "\n".join(md))
    _figure(ctx, case, rows, scheme, n_per_period, mesh, prefix)


def _figure(ctx, case, rows, scheme, n_per_period, mesh, prefix) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    table = sorted(_published(case).values(), key=lambda p: p["mach"])
    ax[0].plot([p["mach"] for p in table], [p["flutter_speed_index"] for p in table], "s--", c="k",
               label="experiment (Yates 1987)")
    ax[1].plot([p["mach"] for p in table], [p["frequency_ratio"] for p in table], "s--", c="k")
    found = [r for r in rows if r["vstar"] is not None]
    ax[0].plot([r["mach"] for r in found], [r["vstar"] for r in found], "o-", c="C0", label=f"euler3d, {scheme}")
    ax[1].plot([r["mach"] for r in found], [r["frequency"] for r in found], "o-", c="C0")
    ax[0].plot([0.901], [0.398], "^", c="C3", label="Zhang, Jiang & Ye (2007), Euler")
    ax[1].plot([0.901], [0.3912], "^", c="C3")
    ax[0].set_ylabel("flutter speed index V*_f")
    ax[1].set_ylabel("omega_f / omega_alpha")
    ax[1].set_xlabel("Mach number")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    own = ", ".join(f"M {r['mach']:g}: {r['n_per_period']}" for r in rows if r["n_per_period"] != n_per_period)
    ctx.save_figure(fig, f"{prefix}boundary.png", f"{case.name}: flutter boundary on euler3d ({mesh} mesh), "
                                                   f"N = {n_per_period}" + (f" ({own})" if own else ""))


STUDY = Study(
    name="euler3d-boundary", description="the wing's flutter boundary across the experiment's Mach numbers on euler3d",
    run=run, out="agard445.6/euler3d/boundary", solver="euler3d",
    cost="1-2 h a Mach number on the coarse mesh (3-6 runs of about 13 min; M 0.901: 3 runs, 42 min)",
    options={"case": Setting("agard445.6", "case name or TOML path (the report folder stays the study's)"),
             "machs": Setting("0.901,0.954,0.960,0.678,0.499", "comma-separated Mach numbers, in search order"),
             "mesh": Setting("", "euler3d's mesh level ('': the case's); another level's report goes to "
                                 "<level>/boundary.*"),
             "frequencies": Setting("data", "the modes' natural frequencies: the data's own stiffnesses, or a "
                                            "set the case publishes (module notes)"),
             "mass_ratio": Setting("published", "each point's published mass ratio, or the case's", ("published", "case")),
             "scheme": Setting("hlm4", "coupling scheme"),
             "n_per_period": Setting(50, "steps per reference flutter period"),
             "n_at": Setting("0.499:100", "MACH:N pairs, comma-separated: the points that take their own steps "
                                          "per reference flutter period (module notes)"),
             "periods": Setting(0.0, "reference flutter periods a run (0: the case's)"),
             "xtol": Setting(1e-3, "relative tolerance of each search's root"),
             "start": Setting(0.0, "the first search's starting V* (0: the case's)"),
             "first_step": Setting(0.1, "each search's first relative bracketing step (smaller for a start near "
                                        "the root)")})
