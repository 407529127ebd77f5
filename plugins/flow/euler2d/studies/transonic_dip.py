"""The ``euler2d-transonic-dip`` study: a case's flutter boundary against the Mach number.

One flutter search per Mach number at ``n_per_period`` steps per reference flutter period, each a
stored unit (kind ``flutter``) with the configuration it depends on, reused by a later run with the
same one: the framework's :func:`benchsuite.boundary.search_boundary`, which runs the searches in the
order given, each starting from the previous point's flutter speed (``start``, else the case's
reference, for the first).  The time step is the reference flutter period over ``n_per_period`` at every Mach
number (the case's ``flutter_frequency``), so the steps per actual period follow the flutter
frequency.  Writes ``report.md``, ``dip.csv`` and ``dip.png``.

Units whose record names another search (``search``) than :data:`SEARCH` were found by it: the seven
points committed with the Isogai report came from the former ``find_flutter`` (a geometric bracket,
then Brent's method to a relative 1e-3) and were migrated from its ``points/`` files; ``--force``
recomputes them with the one search.
"""

from __future__ import annotations

from benchsuite.api import Setting
from benchsuite.boundary import SEARCH
from benchsuite.study import Study, StudyContext
from benchsuite_plugins.flow.euler2d.studies.report_helpers import floats, pyplot, seconds

__all__ = ["SEARCH", "STUDY", "dip_config", "run"]


def dip_config(case, mach: float, scheme: str, n_per_period: int, periods: float, xtol: float,
               settings: dict | None = None) -> dict:
    """What a flutter point depends on (the start guess only changes the runs that find the root)."""
    from benchsuite_plugins.flow.euler2d.solver import SCHEME_VERSION

    return dict(mach=float(mach), case=case.name, structure=dict(case.structure), scheme=scheme,
                n_per_period=int(n_per_period), periods=float(periods), xtol=float(xtol),
                settings=dict(sorted((settings or {}).items())),
                case_settings=dict(sorted(case.solver_settings.get("euler2d", {}).items())),
                flutter_frequency=case.reference("euler2d").get("flutter_frequency"), version=SCHEME_VERSION)


def run(ctx: StudyContext) -> dict:
    """One flutter point per Mach number (:func:`benchsuite.boundary.search_boundary`); ``report.md``,
    ``dip.csv``, ``dip.png``."""
    from benchsuite.boundary import BoundaryPoint, search_boundary
    from benchsuite.simulate import resolve_case

    o = ctx.options
    base = resolve_case(o["case"])
    scheme, n_per_period, xtol = o["scheme"], o["n_per_period"], o["xtol"]
    periods = float(base.periods)
    machs = floats(o["machs"], "machs")
    points = search_boundary(ctx, base, "euler2d", [BoundaryPoint(M) for M in machs], scheme, n_per_period, periods,
                             xtol, o["start"] or None,
                             lambda p: dip_config(base, p.mach, scheme, n_per_period, periods, xtol))
    cfg = dip_config(base, machs[-1], scheme, n_per_period, periods, xtol)
    _write_report(ctx, base, points, cfg, scheme, n_per_period, periods, xtol)
    return {"points": [{k: p[k] for k in ("mach", "flutter_speed_index", "flutter_frequency", "status")}
                       for p in points]}


def _write_report(ctx: StudyContext, base, points: list[dict], cfg: dict, scheme: str, n_per_period: int,
                  periods: float, xtol: float) -> None:
    ref_v = base.reference("euler2d").get("flutter_speed_index")
    rows = ["mach,flutter_speed_index,flutter_frequency,status,runs,wall_time_s"]
    rows += [f"{p['mach']:g},{'' if p['flutter_speed_index'] is None else format(p['flutter_speed_index'], '.8g')},"
             f"{'' if p['flutter_frequency'] is None else format(p['flutter_frequency'], '.6g')},{p['status']},"
             f"{len(p['runs'])},{p['wall_time_s']:.1f}" for p in points]
    ctx.write_text("dip.csv", "\n".join(rows) + "\n")
    searches: dict[str, list[dict]] = {}
    for p in points:
        searches.setdefault(p.get("search", SEARCH), []).append(p)
    md = [*ctx.header(f"{base.name} on `euler2d`: the flutter boundary against the Mach number (the transonic dip)"),
          f"- Case: {base.title}",
          f"- Flutter searches: {scheme}, N = {n_per_period} steps per reference "
          f"flutter period (omega_f = {cfg['flutter_frequency']} omega_alpha at every Mach number, so the steps per "
          f"actual period follow the flutter frequency), {periods:g} periods a run, the root to a relative "
          f"{xtol:g}; mesh and solver settings the case's ({cfg['case_settings'] or 'defaults'}"
          f"{', ' + str(cfg['settings']) if cfg['settings'] else ''})"]
    for name, pts in searches.items():
        where = sorted({p.get("commit", "?")[:7] for p in pts})
        machs = ", ".join(f"{p['mach']:g}" for p in pts)
        md.append(f"- Found by {name}: M {machs} (computed at {', '.join(where)})")
    if any(name != SEARCH for name in searches):
        md.append("- The roots found by another search than this study's own were computed before it and migrated "
                  "into this report's units with every number they carried; `benchsuite validate "
                  "euler2d-transonic-dip --force` recomputes them with the one search (`benchsuite.flutter`)")
    md += ["- Each point is a unit under `units/flutter/` with its configuration, reused by a later run with the "
           "same one (`reused`); `s` is the wall time of its search when it ran", "",
           "| Mach | V_f* | omega_f / omega_alpha | status | runs | steady start-up | s |", "|---|---|---|---|---|---|---|"]
    for p in points:
        v = "—" if p["flutter_speed_index"] is None else f"{p['flutter_speed_index']:.4f}"
        w = "—" if p["flutter_frequency"] is None else f"{p['flutter_frequency']:.4f}"
        st = p.get("steady") or {}
        sm = f"{st.get('iterations', '?')} iterations{' (fallback smoother)' if 'fallback' in str(st.get('smoother', '')) else ''}"
        md.append(f"| {p['mach']:g} | {v} | {w} | {p['status']}{' (reused)' if p.get('reused') else ''} | "
                  f"{len(p['runs'])} | {sm} | {seconds(p['wall_time_s'])} |")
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
    def num(x, spec: str) -> str:                 # a run that could not be identified stores None (JSON's NaN)
        return "—" if x is None or x != x else format(x, spec)

    for p in points:
        md.append(f"- M {p['mach']:g} (from {num(p['start'], '.4g')}): " + "; ".join(
            f"{r['vstar']:.4f} {num(r['growth_rate'], '+.4f')} {num(r['frequency'], '.3f')}" for r in p["runs"]))
    md.append("")
    ctx.write_text("report.md", "\n".join(md))

    plt = pyplot()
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
    ctx.save_figure(fig, "dip.png", f"{base.name}: flutter boundary on euler2d "
                    f"({cfg['case_settings'].get('mesh', 'coarse')} mesh), N = {n_per_period}")


STUDY = Study(
    name="euler2d-transonic-dip", description="flutter boundary against the Mach number on euler2d (the transonic dip)",
    run=run, out="isogai-a/euler2d/transonic-dip", solver="euler2d",
    cost="8-13 min a Mach number",
    options={"machs": Setting("0.7,0.75,0.8,0.825,0.85,0.875,0.9", "comma-separated Mach numbers, in search order"),
             "case": Setting("isogai-a", "case name or TOML path (the report folder stays the study's)"),
             "scheme": Setting("hlm4", "coupling scheme"),
             "n_per_period": Setting(40, "steps per reference flutter period"),
             "xtol": Setting(1e-3, "relative tolerance of each search's root"),
             "start": Setting(0.0, "the first search's starting V* (0: the case's reference)")})
