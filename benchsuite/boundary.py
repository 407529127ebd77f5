"""A flutter boundary: one flutter search per flow condition, each a stored unit, continued from the last root.

What every solver's boundary study shares (euler2d's transonic dip, euler3d's boundary across the
AGARD wing's Mach numbers): for each point, in the order given, a flutter search
(:func:`benchsuite.flutter.find_flutter`) of the case at the point's Mach number and, where the point
names one, its own mass ratio; started from the root of the point nearest in Mach number found so far
(in a monotone order, the previous one's; ``start``, else the solver's reference, else the case's
``vstar``, before any); stored through the study's context as a unit of
kind ``flutter`` under the configuration the study gives it, and each run of a search too (kind
``flutter-run``, that configuration and the run's ``vstar``), so a search stopped part way resumes
from its stored runs.  The start changes only the runs that find a root, so it is not part of a
unit's configuration.  The reports are each study's own.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

from benchsuite.api import Case
from benchsuite.errors import SettingsError
from benchsuite.resume import until_stored
from benchsuite.study import StudyContext

__all__ = ["SEARCH", "BoundaryPoint", "point_case", "runs_wall_time", "search_boundary", "search_name"]

FIRST_STEP = 0.1  # the first relative bracketing step: a root may move by a third from one Mach number to the next


def search_name(first_step: float = FIRST_STEP) -> str:
    """What a unit computed by these searches records as ``search``."""
    return f"benchsuite.flutter.find_flutter (secant refinement, parasitic-mode rules), step {first_step:g}"


#: The default search's record (what the committed units name).
SEARCH = search_name()


@dataclasses.dataclass(frozen=True)
class BoundaryPoint:
    """One flow condition of a boundary: the Mach number and, where they differ from the boundary's,
    the mass ratio and the steps per flutter period (a light wing's stronger coupling may want more)."""

    mach: float
    mu: float | None = None
    n_per_period: int | None = None


def point_case(base: Case, point: BoundaryPoint) -> Case:
    """``base`` at the point's Mach number (and mass ratio)."""
    changes: dict = {"mach": float(point.mach)}
    if point.mu is not None:
        changes["structure"] = {**base.structure, "mu": float(point.mu)}
    return dataclasses.replace(base, **changes)


def runs_wall_time(runs: list[dict]) -> float:
    """A search's cost: its runs' wall time, whichever process ran them (a point stored before the
    points kept it recorded only its own call's, 0 s where every run came from the store)."""
    return sum(float(x.get("wall_time_s") or 0.0) for x in runs)


def _without_response(run: dict) -> dict:
    return {k: v for k, v in run.items() if k != "_response"}


def _stored_run(ctx: StudyContext, cfg: dict, run: Callable) -> dict:
    """One run of a search as the study's stored unit ``cfg``, resumable until it is stored."""
    with until_stored("flutter-run", cfg, fresh=ctx.force) as checkpoint:
        return ctx.unit("flutter-run", cfg, lambda: _without_response(run(checkpoint)))


def search_boundary(ctx: StudyContext, base: Case, solver: str, points: list[BoundaryPoint], scheme: str,
                    n_per_period: int, periods: float, xtol: float, start: float | None,
                    config: Callable[[BoundaryPoint], dict], first_step: float = FIRST_STEP) -> list[dict]:
    """The flutter point of each of ``points`` (module notes), as the stored records: ``mach``,
    ``flutter_speed_index``, ``flutter_frequency``, ``status``, ``start``, ``runs``, ``steady`` (the
    solver's steady start-up), ``wall_time_s`` (its runs', whichever process ran them), ``elapsed_s``
    (the call that found the root: less where it resumed from stored runs), ``search``, ``commit``
    (and ``mu`` and ``n_per_period`` where the point names its own), plus the context's ``reused``.
    ``n_per_period``: the steps per flutter period of a point that names none.  ``first_step``: the
    first relative bracketing step of every search (a start close to the root wants a small one);
    like the start, not in a unit's configuration."""
    from benchsuite.flutter import find_flutter
    from benchsuite.simulate import make_solver, reference_flutter

    keys = [(round(p.mach, 3), p.mu) for p in points]
    twice = sorted({k[0] for k in keys if keys.count(k) > 1})
    if twice:
        raise SettingsError(f"option 'machs': each Mach number once, got {', '.join(f'{m:g}' for m in twice)} twice")
    found: list[tuple[float, float]] = []  # (Mach, root) of the points found so far
    out = []
    for p in points:
        guess = min(found, key=lambda f: abs(f[0] - p.mach))[1] if found else (start or None)

        def search(p=p, v_start=guess) -> dict:
            c = point_case(base, p)
            flow = make_solver(c, solver)
            v0 = v_start if v_start is not None else reference_flutter(c, flow)[0]
            v0 = c.vstar if v0 is None else v0        # no reference speed for this solver: the case's V*
            t0 = time.perf_counter()
            where = f"M {p.mach:g}" + (f", mu {p.mu:g}" if p.mu is not None else "")
            cfg = config(p)
            r = find_flutter(c, flow, scheme, p.n_per_period or n_per_period, periods=periods, vstar_guess=v0, step=first_step,
                             xtol=xtol, on_run=lambda x: ctx.progress(
                                 f"{where}: V* {x.vstar:.4f}, growth {x.growth_rate:+.4f}"),
                             run_cache=lambda v, run: _stored_run(ctx, {**cfg, "vstar": float(v)}, run))
            rec = dict(mach=float(p.mach), flutter_speed_index=r.flutter_speed_index,
                       flutter_frequency=r.flutter_frequency, status=r.status, start=float(v0), runs=list(r.runs),
                       steady=dict(getattr(flow, "steady_info", {})),
                       wall_time_s=runs_wall_time(r.runs),
                       elapsed_s=time.perf_counter() - t0,
                       search=search_name(first_step), commit=ctx.commit)
            if p.mu is not None:
                rec["mu"] = float(p.mu)
            if p.n_per_period is not None:
                rec["n_per_period"] = int(p.n_per_period)
            return rec

        pt = ctx.unit("flutter", config(p), search)
        if pt["flutter_speed_index"] is not None:
            found.append((float(p.mach), float(pt["flutter_speed_index"])))
        out.append(pt)
        ctx.progress(f"M {pt['mach']:g}: V_f* {pt['flutter_speed_index']}, omega_f {pt['flutter_frequency']}, "
                     f"{pt['status']}, {len(pt['runs'])} runs, {runs_wall_time(pt['runs']):.0f} s"
                     f"{' (stored)' if pt['reused'] else ''}")
    return out
