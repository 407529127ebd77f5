r"""The flutter search: the root in ``V*`` of the identified growth rate, at fixed Mach and N.

This is the one search of benchsuite: ``benchsuite flutter``, every flutter unit of a sweep and every
validation study call :func:`flutter_search` (or :func:`find_flutter`, which resolves names first), so
they agree on the same configuration to the last digit.

Each evaluation ``g(V*)`` is one :func:`benchsuite.simulate.simulate` run of ``periods`` flutter
periods; its growth rate is identified by the matrix pencil (:mod:`benchsuite.analysis`).  A run that
diverges counts as growing (its identified growth rate if positive, else ``1 / T_flutter``).

Rules (one set, for every caller):

bracketing
    From ``vstar_guess`` a first relative step ``step`` towards the root (up where the response decays,
    down where it grows), then secant extrapolation (10 % past the predicted root), never further than
    the geometric step ``step * grow^k``; ``unstable`` if the response grows at every speed down to
    ``vmin_factor * vstar_guess``, ``not-bracketed`` if it decays up to ``vmax_factor * vstar_guess``.
    Where the growth rate falls toward the root from one side and the predicted root is within
    ``xtol * vstar_guess`` of the last run, that is the root, unbracketed (a growth rate that curves
    toward its root, as the AGARD wing's at M 0.954, keeps each step 10 % past it short of it).
refinement
    Secant steps safeguarded by the bracket (regula falsi where a secant step leaves it, bisection when
    ``|g|`` stops halving twice), stopping once the next step is below ``xtol * vstar_guess``: the root
    is that last estimate.  A diverged run says only that the response grows: its identified growth
    rate (over the breakdown, often ten times the flutter mode's) makes no secant, so a step from it is
    regula falsi between the bracket's ends, or bisection where an end diverged.
the parasitic-mode verdict
    The mode that grows beyond the root (the run nearest the root on its growing side,
    :func:`growing_run`) is what the root is the onset of.  Where it turns outside ``PARASITIC_BAND``
    times the reference flutter frequency the root is a parasitic (numerical) mode's: the scheme is
    ``unstable`` at this N (:func:`root_status`), and the search stops refining such a root once its
    bracket is within ``parasitic_xtol`` (relative) instead of ``xtol``.

The result (:class:`FlutterResult`) keeps every run with its timings and counters; its
:meth:`FlutterResult.as_dict` is the record a sweep stores.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable


from benchsuite.api import BenchsuiteError, FlowSolver
from benchsuite.plugins import Registry, default_registry
from benchsuite.search_runs import RUN_KEYS, FlutterRun, run_summary  # noqa: F401 - kept importable from here
from benchsuite.simulate import flutter_frequency, make_solver, reference_flutter, resolve_case, simulate

#: A root whose growing mode turns at a frequency outside this band around the reference flutter
#: frequency belongs to a parasitic (numerical) mode: the scheme is unstable there, whatever the root.
PARASITIC_BAND = (0.5, 2.0)
#: A search stops refining a parasitic mode's root once its bracket is this narrow (relative).
PARASITIC_XTOL = 1e-4
#: The search's parameters, everywhere (``benchsuite flutter``, sweeps, studies) unless a caller says.
DEFAULT_SEARCH = {"step": 0.01, "grow": 1.6, "vmin_factor": 0.25, "vmax_factor": 4.0, "xtol": 1e-8, "max_iter": 40}


def in_band(w: float | None, omega_ref: float) -> bool:
    """Whether a frequency is a flutter mode's: within ``PARASITIC_BAND`` of the reference frequency."""
    return w is not None and math.isfinite(w) and PARASITIC_BAND[0] <= w / omega_ref <= PARASITIC_BAND[1]


def is_parasitic(w: float | None, omega_ref: float) -> bool:
    """Whether a known frequency is a parasitic mode's (outside the band); an unknown one is no verdict."""
    return w is not None and math.isfinite(w) and not in_band(w, omega_ref)


def flutter_frequency_at(nearest: float | None, growing: float | None, omega_ref: float | None) -> float | None:
    """A flutter root's frequency: the nearest run's, unless a parasitic mode decays slowest there while
    the mode growing beyond the root is the flutter mode (then the growing run's)."""
    if omega_ref is not None and not in_band(nearest, omega_ref) and in_band(growing, omega_ref):
        return growing
    return nearest


def growing_run(runs: list[dict], v: float) -> dict:
    """Of a flutter search's runs, the one nearest ``v`` whose response grows (the nearest run where
    none does): beyond a root, the mode the root is the onset of.  A run that ran to the end is
    preferred to a diverged one, whose frequency is its breakdown's (where it has one at all)."""
    grow = [r for r in runs if r["search_growth_rate"] > 0] or runs
    known = [r for r in grow if r.get("frequency") is not None and math.isfinite(r["frequency"])]
    whole = [r for r in known if r.get("status") != "diverged"]
    return min(whole or known or grow, key=lambda r: abs(r["vstar"] - v))


def root_status(result: dict, omega_ref: float) -> str:
    """``ok``, ``unstable`` (no root, or the root of a parasitic mode: the mode growing beyond it turns
    outside ``PARASITIC_BAND``) or ``not-bracketed``, of a flutter search's record.

    The growing mode is the record's ``growing_frequency``, or for records from before that was kept,
    found again from its runs (:func:`growing_run`).  A search that stopped at a parasitic root stays
    ``unstable``: its root is refined only to ``parasitic_rule['xtol']``, so a later, wider band cannot
    make it a flutter point (recompute the unit, ``--force``)."""
    status = result.get("status")
    if status != "ok":
        return str(status)
    if result.get("parasitic_stop"):
        return "unstable"
    w = result.get("growing_frequency")
    if w is None:
        root, runs = result.get("flutter_speed_index"), result.get("runs") or []
        w = (growing_run(runs, root)["frequency"] if root is not None and runs and
             all("search_growth_rate" in r for r in runs) else result.get("flutter_frequency"))
    return "unstable" if is_parasitic(w, omega_ref) else "ok"   # an unknown frequency is no verdict


@dataclass
class FlutterResult:
    """What one search found: its raw root, the verdict on it, and every run it took.

    ``search_status`` is the search's own outcome (``ok``: a root was found; ``unstable``: growth at
    every speed down to the lower limit; ``not-bracketed``: decay up to the upper limit); ``status`` is
    the verdict (:func:`root_status`): ``ok`` only where the root is a flutter point, ``unstable``
    also where it is a parasitic mode's.  ``flutter_speed_index`` is the root where the verdict is
    ``ok`` (else ``None``, the root then in ``parasitic_root``).
    """

    search_status: str
    root: float | None
    frequency: float | None
    growing_frequency: float | None
    vstar_guess: float
    runs: list[dict] = field(default_factory=list)
    omega_ref: float | None = None
    parasitic_stop: bool = False
    parasitic_xtol: float = PARASITIC_XTOL
    case: str = ""
    solver: str = ""
    scheme: str = ""
    n_per_period: int = 0

    # -- the verdict ------------------------------------------------------------------------------
    @property
    def status(self) -> str:
        if self.omega_ref is None or self.search_status != "ok":
            return "unstable" if self.parasitic_stop else self.search_status
        return root_status(self.as_dict(), self.omega_ref)

    @property
    def flutter_speed_index(self) -> float | None:
        return self.root if self.status == "ok" else None

    @property
    def flutter_frequency(self) -> float | None:
        return self.frequency if self.status == "ok" else None

    @property
    def parasitic_root(self) -> float | None:
        return self.root if self.status == "unstable" and self.root is not None else None

    @property
    def parasitic_frequency(self) -> float | None:
        return self.growing_frequency if self.parasitic_root is not None else None

    # -- what it cost -----------------------------------------------------------------------------
    @property
    def run_list(self) -> list[FlutterRun]:
        return [FlutterRun.from_dict(r) for r in self.runs]

    @property
    def fluid_solves(self) -> int:
        return int(sum(r["fluid_solves"] for r in self.runs))

    @property
    def wall_time_s(self) -> float:
        return float(sum(r["wall_time_s"] for r in self.runs))

    # -- the stored record ------------------------------------------------------------------------
    def as_dict(self) -> dict:
        """The record a sweep's flutter unit stores (its keys are the store's, unchanged since schema 1)."""
        return {"status": self.search_status, "flutter_speed_index": self.root, "flutter_frequency": self.frequency,
                "growing_frequency": self.growing_frequency, "vstar_guess": self.vstar_guess, "runs": self.runs,
                "n_runs": len(self.runs), "parasitic_stop": self.parasitic_stop,
                "parasitic_rule": {"band": list(PARASITIC_BAND), "xtol": self.parasitic_xtol,
                                   "omega_ref": self.omega_ref}}

    @classmethod
    def from_dict(cls, d: dict, omega_ref: float | None = None, **names: Any) -> "FlutterResult":
        """A stored record back as a result; ``omega_ref`` judges a record from before the rule was kept."""
        rule = d.get("parasitic_rule") or {}
        return cls(search_status=d["status"], root=d.get("flutter_speed_index"), frequency=d.get("flutter_frequency"),
                   growing_frequency=d.get("growing_frequency"), vstar_guess=d.get("vstar_guess", math.nan),
                   runs=list(d.get("runs") or []), omega_ref=rule.get("omega_ref", omega_ref),
                   parasitic_stop=bool(d.get("parasitic_stop")), parasitic_xtol=rule.get("xtol", PARASITIC_XTOL),
                   **names)


def flutter_search(case, flow: FlowSolver, scheme, n_per_period: int, periods: float, vstar_guess: float, *,
                   step: float = DEFAULT_SEARCH["step"], grow: float = DEFAULT_SEARCH["grow"],
                   vmin_factor: float = DEFAULT_SEARCH["vmin_factor"], vmax_factor: float = DEFAULT_SEARCH["vmax_factor"],
                   xtol: float = DEFAULT_SEARCH["xtol"], max_iter: int = DEFAULT_SEARCH["max_iter"], q0=None, qdot0=None,
                   divergence_factor: float = 1e4, omega_ref: float | None = None,
                   parasitic_xtol: float = PARASITIC_XTOL, registry=None,
                   on_run: Callable[[FlutterRun], None] | None = None,
                   run_cache: Callable[[float, Callable[[], dict]], dict] | None = None) -> tuple[FlutterResult, Any]:
    """The flutter speed of one scheme at one N, by the rules of the module notes.

    Parameters
    ----------
    case, flow, scheme
        A resolved case, a prepared flow solver and a scheme (name or class).
    step, grow : float
        First relative bracketing step and the factor by which it grows.
    vmin_factor, vmax_factor : float
        The search stays within ``[vmin_factor, vmax_factor] * vstar_guess``.
    xtol : float
        Relative tolerance on the root (of ``vstar_guess``).
    omega_ref : float or None
        The reference flutter frequency; without it no root is judged parasitic.
    on_run : callable, optional
        Called with each :class:`FlutterRun` as it finishes (progress).
    run_cache : callable, optional
        ``run_cache(vstar, compute) -> run`` returns the stored summary of the run at ``vstar`` or
        ``compute()``'s (and stores it): a search stopped part way resumes from its stored runs, which
        lead it to the same speeds again (the search is deterministic given its runs).  ``compute()``
        returns :func:`run_summary`'s keys, ``period`` and the run's
        :class:`~benchsuite.simulate.Response` under ``_response`` (for a cache that keeps more of it;
        never stored as it is); ``compute(checkpoint)`` runs it resumable (:mod:`benchsuite.resume`).

    Returns
    -------
    (FlutterResult, Response or None)
        The result and the first run's response (at ``vstar_guess``; ``None`` where ``run_cache``
        had it stored).

    Notes
    -----
    At a jump of the identified growth rate (the dominant mode switches at the root) the secant steps
    stall and each further digit costs bisections, about three runs a decade (EALM4 on the Isogai case
    at N = 80: 38 runs, 57 minutes, of which the last 12 came after the bracket was within 1e-4):
    hence ``parasitic_xtol``.
    """
    runs: list[dict] = []
    memo: dict[float, float] = {}
    blown: set[float] = set()     # speeds whose run diverged: growing, by how much unknown
    first: list = []

    def g(v: float) -> float:
        if v in memo:
            return memo[v]

        def compute(checkpoint=None) -> dict:   # checkpoint: where a run cache lets the run resume
            c0 = time.process_time()
            resp = simulate(case, flow, scheme, vstar=v, n_per_period=n_per_period, periods=periods, q0=q0,
                            qdot0=qdot0, registry=registry, divergence_factor=divergence_factor, checkpoint=checkpoint)
            if not runs:
                first.append(resp)
            cpu = time.process_time() - c0 + getattr(resp, "extra", {}).get("earlier_cpu_s", 0.0)
            return dict(run_summary(resp, cpu), period=resp.period, _response=resp)

        got = compute() if run_cache is None else run_cache(v, compute)
        period = got["period"]
        # the run's summary, whatever else a cache kept beside it (NaN comes back from JSON as None)
        run = {k: (math.nan if got[k] is None and k in ("growth_rate", "frequency") else got[k])
               for k in RUN_KEYS if k in got}
        gr = run["growth_rate"]
        if run["status"] == "diverged" and not (gr > 0):
            gr = 1.0 / period
        if not math.isfinite(gr):
            raise BenchsuiteError(f"no growth rate could be identified from the run at V* = {v:.6g} ({run['status']})")
        run["search_growth_rate"] = gr
        if run["status"] == "diverged":
            blown.add(v)
        runs.append(run)
        memo[v] = gr
        if on_run is not None:
            on_run(FlutterRun.from_dict(run))
        return gr

    def result(status: str, root: float | None, nearest: float | None = None, parasitic_stop: bool = False
               ) -> tuple[FlutterResult, Any]:
        freq = grow_freq = None
        if root is not None:
            near = root if nearest is None else nearest
            grow_freq = growing_run(runs, root)["frequency"]
            freq = flutter_frequency_at(next(r["frequency"] for r in runs if r["vstar"] == near), grow_freq, omega_ref)
        return FlutterResult(search_status=status, root=root, frequency=freq, growing_frequency=grow_freq,
                             vstar_guess=vstar_guess, runs=runs, omega_ref=omega_ref, parasitic_stop=parasitic_stop,
                             parasitic_xtol=parasitic_xtol, n_per_period=int(n_per_period)), (first or [None])[0]

    v0 = float(vstar_guess)
    g0 = g(v0)
    if g0 == 0.0:
        return result("ok", v0)
    up = g0 < 0                                        # decaying at V0: flutter lies above
    lo_lim, hi_lim = vmin_factor * v0, vmax_factor * v0

    def toward(x: float, rel: float) -> float:
        return min(x * (1.0 + rel), hi_lim) if up else max(x / (1.0 + rel), lo_lim)

    # bracket: a first step of `step`, then secant extrapolation (10 % past the predicted root), never
    # further than the geometric step `step * grow^k` would go, and that step where the secant points back
    a, ga, h = v0, g0, step
    b = toward(a, h)
    gb = g(b)
    tol = xtol * v0
    if gb != ga and b not in blown:                    # V0 may already be within tol of the root
        x = a - ga * (b - a) / (gb - ga)
        if abs(x - a) <= tol and abs(ga) <= abs(gb):
            return result("ok", x, a)
    while (ga > 0) == (gb > 0):
        # approaching the root from one side: where the secant puts it within tol of the last run, that
        # is the root (as in the refinement below; a run closer to it than tol would add nothing but its cost)
        if gb != ga and abs(gb) < abs(ga) and not {a, b} & blown:
            x = b - gb * (b - a) / (gb - ga)
            if abs(x - b) <= tol:
                return result("ok", x, b)
        if b in (lo_lim, hi_lim):
            return result("not-bracketed" if up else "unstable", None)
        h *= grow
        far = toward(b, h)
        x = b - gb * (b - a) / (gb - ga) if gb != ga else far
        beyond = (x > b) if up else (x < b)
        if beyond:
            x = b + 1.1 * (x - b)
            x = min(x, far) if up else max(x, far)
        else:
            x = far
        a, ga, b = b, gb, x
        gb = g(b)
    lo, glo, hi, ghi = (a, ga, b, gb) if a < b else (b, gb, a, ga)
    xp, gp, xc, gc = a, ga, b, gb                       # the two latest points, newest last
    slow = 0

    def falsi() -> float:
        """Regula falsi between the bracket's ends, or their midpoint where an end diverged."""
        return 0.5 * (lo + hi) if lo in blown or hi in blown else lo - glo * (hi - lo) / (ghi - glo)

    for _ in range(max_iter):
        trusted = xp not in blown and xc not in blown
        if trusted:
            x = xc - gc * (xc - xp) / (gc - gp) if gc != gp else 0.5 * (lo + hi)   # secant
        else:
            x = falsi()                                 # a diverged run's growth is no slope
        if trusted and slow < 2 and abs(x - xc) <= tol:
            return result("ok", x, xc)                  # converged, even on a bracket's end (a run at the root)
        if slow >= 2:
            x, slow = 0.5 * (lo + hi), 0                # |g| not halving: bisect
        if not lo < x < hi:
            x = falsi()                                 # regula falsi inside the bracket
            if not lo < x < hi:
                x = 0.5 * (lo + hi)
        if abs(x - xc) <= tol:
            return result("ok", x, xc)                  # the last secant estimate, within tol of the last run
        if trusted and abs(gp) < abs(gc) and gp != gc:  # or of the better of the last two
            xb = xp - gp * (xp - xc) / (gp - gc)
            if abs(xb - xp) <= tol:
                return result("ok", xb, xp)
        if hi - lo <= tol:
            best = lo if abs(glo) < abs(ghi) else hi
            return result("ok", best)
        if hi - lo <= parasitic_xtol * v0 and omega_ref is not None and is_parasitic(
                growing_run(runs, lo if glo > 0 else hi)["frequency"], omega_ref):
            # what grows beyond the root is a parasitic mode: not a flutter point, however precisely pinned
            best = lo if abs(glo) < abs(ghi) else hi
            return result("ok", falsi(), best, parasitic_stop=True)
        gx = g(x)
        if gx == 0.0:
            return result("ok", x)
        slow = slow + 1 if abs(gx) > 0.5 * abs(gc) else 0
        if (gx > 0) == (glo > 0):
            lo, glo = x, gx
        else:
            hi, ghi = x, gx
        xp, gp, xc, gc = xc, gc, x, gx
    return result("ok", xc)


def find_flutter(case, solver: str | FlowSolver | None = None, scheme: str = "hlm4", n_per_period: int = 200, *,
                 periods: float | None = None, vstar_guess: float | None = None, solver_settings: dict | None = None,
                 registry: Registry | None = None, on_run: Callable[[FlutterRun], None] | None = None,
                 run_cache: Callable[[float, Callable[[], dict]], dict] | None = None,
                 **search: Any) -> FlutterResult:
    """:func:`flutter_search` from names: resolve the case, make and prepare the solver, start at the
    solver's reference flutter speed (else the case's ``vstar``), judge roots against the reference
    flutter frequency.  ``search`` overrides :data:`DEFAULT_SEARCH` (``xtol``, ``step``, ...)."""
    registry = registry or default_registry()
    case = resolve_case(case, registry)
    flow = make_solver(case, solver, solver_settings, registry)
    if vstar_guess is None:
        vref = reference_flutter(case, flow)[0]
        vstar_guess = vref if vref is not None else case.vstar
    unknown = set(search) - set(DEFAULT_SEARCH) - {"q0", "qdot0", "divergence_factor", "parasitic_xtol"}
    if unknown:
        raise TypeError(f"find_flutter: unknown search parameter(s) {', '.join(sorted(unknown))}")
    params = {**DEFAULT_SEARCH, **search}
    res, _ = flutter_search(case, flow, scheme, n_per_period, float(case.periods if periods is None else periods),
                            vstar_guess, omega_ref=flutter_frequency(case, flow), registry=registry, on_run=on_run,
                            run_cache=run_cache, **params)
    res.case, res.solver = case.name, flow.name
    res.scheme = scheme if isinstance(scheme, str) else scheme.name
    return res
