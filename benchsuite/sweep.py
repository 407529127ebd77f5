r"""N sweeps: how many steps per flutter period each coupling scheme needs, how fast it converges, what it costs.

A sweep is a *plan* (case, flow solver and its settings, schemes, the list of N, periods, the
search and stability parameters; see :func:`make_plan`) turned into independent *units*, each one
stored as it finishes (:mod:`benchsuite.store`):

``flutter`` unit (one per scheme and N)
    A flutter search (:func:`flutter_search`): the root in ``V*`` of the identified growth rate of
    runs of ``periods`` flutter periods, from ``V0`` (the flow solver's linear reference where it
    has one, else the case's ``vstar``).  Its runs give the convergence table, their timings the
    cost table, and the first one (at ``V0``, the same speed for every N) the response figures.
``stability`` unit (one per scheme, N and V*)
    One short run (``stability_periods``) at a sub-critical speed ``V1 = fraction * V_ref`` or at
    the flutter point ``V2 = V_ref``.

The stability limit of a scheme is found by scanning N up a geometric grid and bisecting
(:class:`StabilityScan`); the N at which a run is needed depends on earlier verdicts, so the
:class:`Planner` works out, from what is known so far, which units are needed next.  The same
planner, fed from the store only, is what :mod:`benchsuite.report` replays: a report never
recomputes.

Stability criterion (:func:`verdict`), at both ``V1`` and ``V2``: the run stays bounded (no
divergence: ``max |E|`` below ``1e4`` times its initial value over ``stability_periods``), and the
growth rate identified from it (matrix pencil, fastest-growing significant oscillatory mode) agrees
with the converged one within a band,

.. math::
    \sigma_c - \tau_d s \le \sigma \le \sigma_c + \tau_g s, \qquad s = |\sigma_c(V_1)|,

``tau_g = tolerance = 0.5`` on the growing side and ``tau_d = damping_tolerance = 1.0`` on the damped
side: growth beyond the converged response is what instability is, while extra numerical damping is
an error of accuracy, tolerated up to twice the converged damping.  ``sigma_c`` is exact where the
flow solver gives its coupled linear system (:meth:`~benchsuite.api.FlowSolver.monolithic_matrix`:
the least-damped oscillatory eigenvalue), else the median over the plan's schemes of the growth
rates of their runs at the finest N that stay bounded and turn near the flutter frequency
(``PARASITIC_BAND``): one reference for all, so that a scheme unstable at every N (explicit Adams
with the flow's own added mass, for one) is not measured against itself.  At the flutter point the
growing-side band is a flutter speed some per cent or less below ``V_ref`` (the report works out how much from the slope ``d sigma / d V*`` there).
"""

from __future__ import annotations

import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import heapq
import itertools
import json
import logging
import math
import os
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from benchsuite.api import BenchsuiteError, Case, FlowSolver
from benchsuite.executors import limit_blas_threads, make_executor
from benchsuite.flutter import (DEFAULT_SEARCH, PARASITIC_BAND, PARASITIC_XTOL, flutter_search,  # noqa: F401
                                growing_run, in_band, root_status, run_summary)
from benchsuite.store import CorruptResult, Record, ResultsStore, config_key, provenance
from benchsuite.structure import initial_state

PAPER_N = (40, 75, 100, 200, 600, 1800, 3600)
TABLES = ("convergence", "stability", "cost")
DEFAULT_STABILITY = {"fraction": 0.9, "periods": 10.0, "tolerance": 0.5, "damping_tolerance": 1.0,
                     "grid_ratio": 1.5}
HISTORY_SAMPLES_PER_PERIOD = 200


# =================================================================================================
# the plan and its units
# =================================================================================================
def case_config(case: Case, solver: str) -> dict:
    """What of a case determines a run with ``solver`` (title, source file and run defaults do not).

    The case file's reference point for this solver (``[reference.<solver>]``) is part of it where
    there is one: it fixes ``T_flutter`` and so ``dt``.
    """
    out = {"name": case.name, "structure": dict(case.structure), "mach": float(case.mach),
           "flutter_frequency": None if case.flutter_frequency is None else float(case.flutter_frequency),
           "perturbation": {k: [float(x) for x in v] for k, v in (case.perturbation or {}).items()},
           "airfoil": case.airfoil}
    ref = case.reference(solver) if hasattr(case, "reference") else {}
    if ref:
        out["references"] = {solver: ref}
    return out


def case_from_config(cfg: dict, solver: str, vstar: float = 1.0) -> Case:
    extra = {"references": dict(cfg["references"])} if cfg.get("references") else {}
    return Case(name=cfg["name"], structure=dict(cfg["structure"]), mach=cfg["mach"], default_solver=solver,
                vstar=vstar, flutter_frequency=cfg.get("flutter_frequency"), perturbation=dict(cfg.get("perturbation") or {}),
                airfoil=cfg.get("airfoil"), **extra)


def parse_n_list(text: str | list | tuple | None) -> list[int]:
    """``"40,75,100"`` -> ``[40, 75, 100]`` (sorted, unique); bad or empty lists are a :class:`BenchsuiteError`."""
    if text is None:
        return list(PAPER_N)
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for item in items:
        s = str(item).strip()
        if not s:
            continue
        try:
            n = int(s)
        except ValueError:
            raise BenchsuiteError(f"--n-per-period: {s!r} is not a whole number") from None
        if n <= 0:
            raise BenchsuiteError(f"--n-per-period: N must be positive, got {n}")
        out.append(n)
    if not out:
        raise BenchsuiteError("--n-per-period: the list of N is empty")
    return sorted(set(out))


def parse_schemes(text: str | list | None, registry) -> list[str]:
    known = registry.names("schemes")
    if text is None or text == "all" or text == ["all"]:
        return list(known)
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text) if s.strip()]
    if not items:
        raise BenchsuiteError("--schemes: the list of schemes is empty")
    if "all" in items:
        return list(known)
    for name in items:
        registry.scheme(name)             # an unknown name is an error listing the known ones
    return list(dict.fromkeys(items))


def parse_tables(text: str | list | None) -> list[str]:
    if text is None:
        return list(TABLES)
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text) if s.strip()]
    if not items:
        raise BenchsuiteError("--tables: the list of tables is empty")
    bad = [t for t in items if t not in TABLES]
    if bad:
        raise BenchsuiteError(f"--tables: unknown table {bad[0]!r}; known: {', '.join(TABLES)}")
    return [t for t in TABLES if t in items]


def make_plan(case: Case, solver: str | None = None, schemes: list[str] | str | None = None,
              n_per_period: list[int] | str | None = None, *, tables: list[str] | str | None = None,
              periods: float | None = None, solver_settings: dict | None = None, search: dict | None = None,
              stability: dict | None = None, search_start: float | None = None, registry=None) -> dict:
    """A sweep plan: everything that determines its results, as plain JSON-able data.

    ``search_start`` is the V* where every flutter search starts; by default the case's reference
    flutter speed for the solver (else the case's V*).  A start near the root saves a search about two
    runs; it changes the units (their ``vstar_guess``), not the reference the errors are taken from.

    Bad input (unknown scheme or table, empty N list, N below a scheme's minimum, unknown solver
    setting) is a :class:`BenchsuiteError` raised before anything runs or is stored.
    """
    from benchsuite.api import resolve_settings
    from benchsuite.plugins import default_registry

    registry = registry or default_registry()
    solver_name = solver or case.default_solver
    solver_cls = registry.solver(solver_name)
    settings = resolve_settings(f"flow solver {solver_name!r}", solver_cls.settings_spec,
                                {**case.solver_settings.get(solver_name, {}), **(solver_settings or {})})
    names = parse_schemes(schemes, registry)
    ns = parse_n_list(n_per_period)
    for name in names:
        lo = registry.scheme(name).min_steps_per_period
        if ns[0] < lo:
            raise BenchsuiteError(f"--n-per-period: N = {ns[0]} is below the minimum of scheme {name!r} "
                                  f"({lo} steps per period)")
    periods = float(case.periods if periods is None else periods)
    if not (periods > 0 and math.isfinite(periods)):
        raise BenchsuiteError(f"--periods must be positive, got {periods}")
    stab = {**DEFAULT_STABILITY, **(stability or {})}
    # where each scheme's stability scan starts: its own minimum N, at least 4
    stab["n_min"] = {name: max(int(registry.scheme(name).min_steps_per_period), 4) for name in names}
    if not 0.0 < stab["fraction"] < 1.0:
        raise BenchsuiteError(f"--stability-fraction must lie in (0, 1), got {stab['fraction']}")
    if not (stab["periods"] > 0 and stab["tolerance"] > 0 and stab["damping_tolerance"] > 0 and stab["grid_ratio"] > 1):
        raise BenchsuiteError("stability periods and tolerances must be positive and the grid ratio above 1")
    if search_start is not None and not (search_start > 0 and math.isfinite(search_start)):
        raise BenchsuiteError(f"--search-start must be a positive V*, got {search_start}")
    q0, qd0 = initial_state(case)
    extra = {} if search_start is None else {"search_start": float(search_start)}
    return {
        **extra,
        "case": case_config(case, solver_name),
        "case_vstar": float(case.vstar),
        "solver": {"name": solver_name, "settings": settings},
        "schemes": names,
        "n_per_period": ns,
        "periods": periods,
        "tables": parse_tables(tables),
        "search": {**DEFAULT_SEARCH, **(search or {})},
        "stability": stab,
        "q0": [float(x) for x in q0],
        "qdot0": [float(x) for x in qd0],
        "divergence_factor": 1.0e4,
        "history_samples_per_period": HISTORY_SAMPLES_PER_PERIOD,
        "published": dict(case.published),  # printed beside the results, in no unit's configuration
    }


def _base_config(plan: dict, kind: str, scheme: str, n: int) -> dict:
    return {"kind": kind, "case": plan["case"], "solver": plan["solver"], "scheme": scheme, "n_per_period": int(n),
            "q0": plan["q0"], "qdot0": plan["qdot0"], "divergence_factor": plan["divergence_factor"],
            "history_samples_per_period": plan["history_samples_per_period"]}


def flutter_config(plan: dict, scheme: str, n: int, vstar_guess: float) -> dict:
    return {**_base_config(plan, "flutter", scheme, n), "periods": plan["periods"], "vstar_guess": float(vstar_guess),
            "search": plan["search"]}


def stability_config(plan: dict, scheme: str, n: int, vstar: float) -> dict:
    return {**_base_config(plan, "stability", scheme, n), "periods": float(plan["stability"]["periods"]),
            "vstar": float(vstar)}


# =================================================================================================
# running one unit (in a worker)
# =================================================================================================
_SOLVERS: dict[str, FlowSolver] = {}


def _flow_for(config: dict, case: Case, registry) -> FlowSolver:
    from benchsuite.simulate import make_solver

    # one instance per thread: a flow solver holds the state of the run it is in (Dask workers may be threads)
    key = json.dumps([config["case"], config["solver"], id(registry) if registry is not None else None,
                      threading.get_ident()], sort_keys=True)
    flow = _SOLVERS.get(key)
    if flow is None:
        if len(_SOLVERS) > 8:
            _SOLVERS.clear()
        flow = make_solver(case, config["solver"]["name"], config["solver"]["settings"], registry)
        _SOLVERS[key] = flow
    return flow


def _history(resp, samples_per_period: int) -> dict[str, np.ndarray]:
    stride = max(1, math.ceil(resp.n_per_period / samples_per_period))
    idx = np.arange(0, len(resp.t), stride)
    if idx[-1] != len(resp.t) - 1:
        idx = np.append(idx, len(resp.t) - 1)
    return {"t": resp.t[idx], "q": resp.q[idx]}


def _scheme_info(cls) -> dict:
    return {"order": cls.order, "family": cls.family or "", "fluid_solves_per_step": cls.fluid_solves_per_step,
            "history": cls.history, "min_steps_per_period": cls.min_steps_per_period}


def execute_unit(config: dict, registry=None) -> dict:
    """Compute one unit; never raises for a failing run: returns ``{"failed": True, "error": ...}`` instead.

    Returns ``{"result": dict, "arrays": dict}`` for a unit that ran (a run that diverges is a result).
    """
    limit_blas_threads(1)
    with _captured_warnings() as warnings:
        out = _execute_unit(config, registry)
    if warnings:
        out["warnings"] = warnings
    return out


class _ListHandler(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


class _captured_warnings:
    """Collect the ``benchsuite`` logger's warnings of one unit, to hand them back to the sweep (once each)."""

    def __enter__(self) -> list[str]:
        self.logger = logging.getLogger("benchsuite")
        self.handler = _ListHandler()
        self.propagate = self.logger.propagate
        self.logger.addHandler(self.handler)
        self.logger.propagate = False
        return self.handler.messages

    def __exit__(self, *exc) -> bool:
        self.logger.removeHandler(self.handler)
        self.logger.propagate = self.propagate
        return False


def _execute_unit(config: dict, registry=None) -> dict:
    from benchsuite.plugins import default_registry
    from benchsuite.simulate import flutter_frequency

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        reg = registry or default_registry()
        scheme_cls = reg.scheme(config["scheme"])
        guess = config.get("vstar_guess", config.get("vstar", 1.0))
        case = case_from_config(config["case"], config["solver"]["name"], guess)
        flow = _flow_for(config, case, reg)
        q0, qd0 = np.asarray(config["q0"], float), np.asarray(config["qdot0"], float)
        if config["kind"] == "flutter":
            s = config["search"]
            found, first = flutter_search(case, flow, scheme_cls, config["n_per_period"], config["periods"], guess,
                                        step=s["step"], grow=s["grow"], vmin_factor=s["vmin_factor"],
                                        vmax_factor=s["vmax_factor"], xtol=s["xtol"], max_iter=s["max_iter"],
                                        q0=q0, qdot0=qd0, divergence_factor=config["divergence_factor"],
                                        omega_ref=flutter_frequency(case, flow), registry=reg)
            res, resp = found.as_dict(), first
        elif config["kind"] == "stability":
            from benchsuite.simulate import simulate

            c1 = time.process_time()
            resp = simulate(case, flow, scheme_cls, vstar=config["vstar"], n_per_period=config["n_per_period"],
                            periods=config["periods"], q0=q0, qdot0=qd0, registry=reg,
                            divergence_factor=config["divergence_factor"])
            res = run_summary(resp, time.process_time() - c1)
        else:
            raise BenchsuiteError(f"unknown unit kind {config['kind']!r}")
        res.update(scheme_info=_scheme_info(scheme_cls), dof_names=list(resp.dof_names), dt=resp.dt,
                   period=resp.period, unit_wall_time_s=time.perf_counter() - t0,
                   unit_cpu_time_s=time.process_time() - c0, worker_pid=os.getpid())
        return {"result": res, "arrays": _history(resp, config["history_samples_per_period"])}
    except Exception as exc:  # noqa: BLE001 - a run that raises is a recorded failure, not the sweep's end
        return {"failed": True, "error": f"{type(exc).__name__}: {exc}",
                "traceback": "".join(traceback.format_exception(exc, limit=-8))}


# =================================================================================================
# references and the stability criterion
# =================================================================================================
FAILED = object()   # a unit that failed and left no record


def is_failed(rec: Any) -> bool:
    """Whether a lookup answer is a failed unit (the sentinel, or a stored record of a failure)."""
    return rec is FAILED or (isinstance(rec, Record) and rec.status == "failed")


def least_damped_oscillatory(S: np.ndarray) -> tuple[float, float]:
    """``(growth_rate, frequency)`` of the oscillatory eigenvalue of ``S`` with the largest real part."""
    lam = np.linalg.eigvals(np.asarray(S, float))
    osc = lam[np.abs(lam.imag) > 1e-8 * max(1.0, float(np.max(np.abs(lam))))]
    if osc.size == 0:
        raise BenchsuiteError("the coupled linear system has no oscillatory mode")
    k = int(np.argmax(osc.real))
    return float(osc[k].real), float(abs(osc[k].imag))


def verdict(run: dict | None, conv: tuple[float, float], scale: float, tol: float, tol_damping: float) -> tuple[bool, str]:
    """Whether one stability run passes (see the module notes), and why not.

    ``conv = (sigma_c, omega_c)``; the run passes when it did not diverge and
    ``sigma_c - tol_damping * scale <= sigma <= sigma_c + tol * scale``.
    """
    if run is None:
        return False, "no result"
    if run.get("status") != "ok":
        return False, f"diverged ({run.get('reason') or 'unbounded'})"
    g, w = run.get("growth_rate"), run.get("frequency")
    if g is None or not math.isfinite(g):
        return False, "no oscillatory response could be identified"
    sc = conv[0]
    if abs(sc) < 1e-12 * max(1.0, abs(conv[1])):
        sc = 0.0
    seen = f"σ = {g:+.4g} at ω = {w:.4g}" if w is not None and math.isfinite(w) else f"σ = {g:+.4g}"
    if g > sc + tol * scale:
        return False, f"{seen}: above the band's top σ_c + {tol * scale:.3g} = {sc + tol * scale:+.4g} (grows, or decays too slowly)"
    if g < sc - tol_damping * scale:
        return False, f"{seen}: below the band's bottom σ_c − {tol_damping * scale:.3g} = {sc - tol_damping * scale:+.4g} (over-damped)"
    return True, ""


class StabilityScan:
    """The smallest N that passes, by scanning a geometric grid of N and bisecting.

    The grid runs from ``n_min`` up by ``ratio`` to ``n_max``.  A pass counts once the next grid
    point passes too (a confirmation against isolated lucky passes); the limit is then bisected
    between the last failing N and the passing grid point.  Everything is a pure function of the
    verdicts fed so far, so a report can replay it from stored runs.
    """

    def __init__(self, n_min: int, n_max: int, ratio: float = 1.5) -> None:
        n_min, n_max = max(1, int(n_min)), max(1, int(n_max))
        grid, n = [], n_min
        while n < n_max:
            grid.append(n)
            n = max(n + 1, math.ceil(n * ratio))
        grid.append(max(n_max, n_min))
        self.grid = grid
        self.verdicts: dict[int, bool] = {}
        self.limit: int | None = None
        self.below: int | None = None
        self.done = False

    def feed(self, n: int, passed: bool) -> None:
        self.verdicts[int(n)] = bool(passed)

    def next_n(self) -> int | None:
        """The N whose verdict is needed next; ``None`` once the limit is known (then see ``limit``, ``below``)."""
        v, grid = self.verdicts, self.grid
        last_fail: int | None = None
        k = 0
        while k < len(grid):
            n = grid[k]
            if n not in v:
                return n
            if not v[n]:
                last_fail, k = n, k + 1
                continue
            if k + 1 < len(grid):
                m = grid[k + 1]
                if m not in v:
                    return m
                if not v[m]:
                    last_fail, k = m, k + 2
                    continue
            lo, hi = last_fail, n
            if lo is None:
                return self._finish(hi, None)
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if mid not in v:
                    return mid
                if v[mid]:
                    hi = mid
                else:
                    lo = mid
            return self._finish(hi, lo)
        return self._finish(None, grid[-1])

    def _finish(self, limit: int | None, below: int | None) -> None:
        self.limit, self.below, self.done = limit, below, True
        return None


# =================================================================================================
# the planner: which units are needed, given what is known
# =================================================================================================
@dataclass
class SchemeStability:
    scheme: str
    scan: StabilityScan
    trail: list = field(default_factory=list)       # (N, [(label, V, config, record, passed, why)], passed)
    status: str = "pending"                         # pending | done | failed | no-reference
    conv: dict = field(default_factory=dict)        # label -> (sigma_c, omega_c)


@dataclass
class Analysis:
    """What a plan's known units say: references, flutter results, stability outcomes."""

    plan: dict
    reference: dict = field(default_factory=dict)
    flutter: dict = field(default_factory=dict)       # (scheme, N) -> (config, Record | FAILED | None)
    stability: dict = field(default_factory=dict)     # scheme -> SchemeStability
    needed: list = field(default_factory=list)        # configs needed now and not known
    complete: bool = False
    omega_ref: float = math.nan                       # the reference flutter frequency fixing dt = T_f / N
    vstar0: float = math.nan                          # where every flutter search starts
    conditions: list = field(default_factory=list)    # [(label, V*)] of the stability runs
    conv_source: str = ""                             # "exact" or "finest": where sigma_c, omega_c come from
    conv_schemes: dict = field(default_factory=dict)  # label -> schemes whose finest-N runs gave sigma_c ("finest")


class Planner:
    """Turns a plan and a ``lookup(config) -> Record | FAILED | None`` into the units needed next."""

    def __init__(self, plan: dict, registry=None) -> None:
        from benchsuite.plugins import default_registry
        from benchsuite.simulate import flutter_frequency, reference_flutter
        from benchsuite.structure import structure_from_case

        self.plan = plan
        self.registry = registry or default_registry()
        solver_cls = self.registry.solver(plan["solver"]["name"])
        case = case_from_config(plan["case"], plan["solver"]["name"], plan["case_vstar"])
        flow = solver_cls(**plan["solver"]["settings"])            # queried, never prepared here
        self.case, self.flow = case, flow
        vref, _, source = reference_flutter(case, flow)       # the case file's for this solver, else exact
        self.has_reference = vref is not None
        self.ref_vstar = float(vref) if vref is not None else None
        self.ref_source = source
        self.vstar0 = float(plan["search_start"]) if plan.get("search_start") is not None else \
            self.ref_vstar if vref is not None else float(plan["case_vstar"])
        self.omega_ref = float(flutter_frequency(case, flow))
        self.structure = structure_from_case(case)
        self.monolithic = (lambda v: flow.monolithic_matrix(case, self.structure, v))
        self._configs: dict[tuple, dict] = {}
        self._keys: dict[int, str] = {}
        self._exact: dict[float, tuple[float, float] | None] = {}

    def config(self, kind: str, scheme: str, n: int, v: float) -> dict:
        """The unit configuration (one object per unit, so that its key is hashed once)."""
        k = (kind, scheme, int(n), float(v))
        cfg = self._configs.get(k)
        if cfg is None:
            build = flutter_config if kind == "flutter" else stability_config
            cfg = self._configs[k] = build(self.plan, scheme, n, v)
            self._keys[id(cfg)] = config_key(cfg)
        return cfg

    def key_of(self, cfg: dict) -> str:
        return self._keys.get(id(cfg)) or config_key(cfg)

    # -- the stability conditions ---------------------------------------------------------------
    def conditions(self, vref: float) -> list[tuple[str, float]]:
        f = self.plan["stability"]["fraction"]
        return [(f"{f:g} V_f", f * vref), ("V_f", vref)]

    def exact_growth(self, v: float) -> tuple[float, float] | None:
        if v not in self._exact:
            S = self.monolithic(v)
            self._exact[v] = None if S is None else least_damped_oscillatory(S)
        return self._exact[v]

    def _converged_growth(self, an: Analysis, vref: float, need: Callable[[dict], Any]) -> dict:
        """``label -> (sigma_c, omega_c)`` at each stability condition: exact where the flow solver gives
        its coupled linear system, else the median over the plan's schemes of their runs at the finest N
        that stay bounded and turn at the flutter frequency (within ``PARASITIC_BAND`` of ``omega_ref``: a
        scheme whose parasitic mode grows even there is no reference).  ``None``: runs pending; ``()``: no
        run qualifies.  Which schemes counted goes to ``an.conv_schemes``."""
        ns = self.plan["n_per_period"]
        out: dict = {}
        for label, v in self.conditions(vref):
            ex = self.exact_growth(v)
            if ex is not None:
                out[label], an.conv_source = ex, "exact"
                continue
            an.conv_source = "finest"
            samples, names, waiting = [], [], False
            for scheme in self.plan["schemes"]:
                rec = need(self.config("stability", scheme, ns[-1], v))
                if rec is None:
                    waiting = True
                    continue
                if is_failed(rec) or rec.result.get("status") != "ok":
                    continue
                g, w = rec.result.get("growth_rate"), rec.result.get("frequency")
                if g is None or not math.isfinite(g) or not in_band(w, self.omega_ref):
                    continue
                samples.append((g, w))
                names.append(scheme)
            an.conv_schemes[label] = names
            if waiting:
                out[label] = None
            elif samples:
                a = np.array(samples)
                out[label] = (float(np.median(a[:, 0])), float(np.median(a[:, 1])))
            else:
                out[label] = ()
        return out

    # -- the analysis -------------------------------------------------------------------------------
    def analyse(self, lookup: Callable[[dict], Any]) -> Analysis:
        plan = self.plan
        an = Analysis(plan=plan, omega_ref=self.omega_ref, vstar0=self.vstar0)
        tables = plan["tables"]
        needed: list[dict] = []
        seen: set[str] = set()

        def need(cfg: dict) -> Any:
            rec = lookup(cfg)
            if rec is None:
                k = self.key_of(cfg)
                if k not in seen:
                    seen.add(k)
                    needed.append(cfg)
            return rec

        # flutter searches: for the convergence and cost tables, and for a converged reference
        ns = plan["n_per_period"]
        want_all = "convergence" in tables or "cost" in tables
        want_ref = "stability" in tables and not self.has_reference
        for scheme in plan["schemes"]:
            for n in ns:
                if want_all or (want_ref and n == ns[-1]):
                    cfg = self.config("flutter", scheme, n, self.vstar0)
                    an.flutter[(scheme, n)] = (cfg, need(cfg))

        # the reference flutter speed
        if self.has_reference:
            kind = "case" if "flutter_speed_index" in self.case.reference(self.flow.name) else "exact"
            an.reference = {"vstar": self.ref_vstar, "frequency": self.omega_ref, "source": self.ref_source, "kind": kind,
                            "note": "benchsuite.simulate.reference_flutter: the case file's [reference.<solver>], "
                                    "else the flow solver's exact linear reference"}
        else:
            finest = [an.flutter.get((s, ns[-1]), (None, None))[1] for s in plan["schemes"]]
            if all(r is not None for r in finest):
                vals = [v for _, v in finest_roots(an)]
                if vals:
                    an.reference = {"vstar": float(np.median(vals)), "frequency": self.omega_ref, "kind": "converged",
                                    "source": f"converged: median over {len(vals)} schemes of V*_f at N = {ns[-1]}",
                                    "note": "no reference flutter point for this case and solver"}
        vref = an.reference.get("vstar")
        if vref is not None:
            an.conditions = self.conditions(vref)

        # stability scans
        if "stability" in tables:
            st = plan["stability"]
            common = self._converged_growth(an, vref, need) if vref is not None else {}
            for scheme in plan["schemes"]:
                n_min = st.get("n_min", {}).get(scheme) or max(self.registry.scheme(scheme).min_steps_per_period, 4)
                ss = SchemeStability(scheme, StabilityScan(n_min, ns[-1], st["grid_ratio"]))
                an.stability[scheme] = ss
                if vref is None:
                    ss.status = "no-reference" if all(r is not None for r in
                                                      [an.flutter.get((s, ns[-1]), (None, None))[1] for s in plan["schemes"]]) else "pending"
                    continue
                conds = self.conditions(vref)
                # converged growth rates: exact, else the median over the schemes at the finest N
                if any(common[label] is None for label, _ in conds):
                    continue  # pending
                if any(common[label] == () for label, _ in conds):
                    ss.status = "no-reference"
                    continue
                ss.conv = {label: common[label] for label, _ in conds}
                scale = max(abs(ss.conv[conds[0][0]][0]), 1e-3 * ss.conv[conds[0][0]][1])
                while True:
                    n = ss.scan.next_n()
                    if n is None:
                        ss.status = "done"
                        break
                    entries, waiting, failed = [], False, False
                    for label, v in conds:
                        cfg = self.config("stability", scheme, n, v)
                        rec = need(cfg)
                        if rec is None:
                            waiting = True
                            entries.append((label, v, cfg, None, None, "pending"))
                        elif is_failed(rec):
                            failed = True
                            entries.append((label, v, cfg, rec, False, "failed"))
                        else:
                            passed, why = verdict(rec.result, ss.conv[label], scale, st["tolerance"],
                                                  st["damping_tolerance"])
                            entries.append((label, v, cfg, rec, passed, why))
                    if failed:
                        ss.status = "failed"
                        ss.trail.append((n, entries, None))
                        break
                    if waiting:
                        break
                    passed = all(e[4] for e in entries)
                    ss.trail.append((n, entries, passed))
                    ss.scan.feed(n, passed)
        an.needed = needed
        an.complete = not needed and all(ss.status in ("done", "failed", "no-reference")
                                          for ss in an.stability.values())
        return an


def finest_roots(an: Analysis) -> list[tuple[str, float]]:
    """``(scheme, V*_f)`` of the known flutter searches at the plan's finest N whose root is a flutter mode's."""
    n = an.plan["n_per_period"][-1]
    out = []
    for s in an.plan["schemes"]:
        rec = an.flutter.get((s, n), (None, None))[1]
        if isinstance(rec, Record) and root_status(rec.result, an.omega_ref) == "ok":
            out.append((s, rec.result["flutter_speed_index"]))
    return out


# =================================================================================================
# the sweep: a scheduling loop over an executor
# =================================================================================================
@dataclass
class SweepOutcome:
    plan: dict
    analysis: Analysis
    known: dict                      # key -> Record | FAILED
    failures: dict                   # key -> (config, error)
    reused: int = 0
    computed: int = 0
    corrupt: list = field(default_factory=list)
    wall_time_s: float = 0.0
    executor: str = ""

    @property
    def total(self) -> int:
        return self.reused + self.computed + len(self.failures)


class _Progress:
    """Rich progress on stderr: units done, reused, failed, and an ETA over the units computed.

    Where stderr is not a terminal (a log file, CI, ``nohup``), one plain line per finished unit
    instead, so that a sweep of hours shows where it is."""

    def __init__(self, enabled: bool, title: str) -> None:
        self.bar = None
        self.lines = False
        if enabled:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            con = Console(stderr=True)
            if not con.is_terminal:
                self.lines = True
                return
            self.bar = Progress(TextColumn("{task.description}"), BarColumn(bar_width=24),
                                TextColumn("{task.fields[done]}/{task.fields[known]} done · {task.fields[reused]} reused · "
                                           "{task.fields[failed]} failed"),
                                TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=con, transient=True)
            self.bar.start()
            self.task = self.bar.add_task(title, total=1, done=0, known=0, reused=0, failed=0)

    def update(self, *, done: int, known: int, reused: int, failed: int, work_done: float, work_total: float) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=work_done, total=max(work_total, 1e-9), done=done, known=known,
                            reused=reused, failed=failed)

    def unit(self, text: str) -> None:
        """A finished unit's line (where there is no bar)."""
        if self.lines:
            print(f"{time.strftime('%H:%M:%S')} {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _unit_cost(config: dict, registry) -> float:
    """A rough cost estimate (steps times fluid solves a step; a search takes about four runs)."""
    try:
        fs = registry.scheme(config["scheme"]).fluid_solves_per_step or 1
    except BenchsuiteError:
        fs = 1
    steps = config["n_per_period"] * config["periods"]
    return steps * (1.0 + 0.3 * (fs - 1)) * (4.0 if config["kind"] == "flutter" else 1.0)


def run_sweep(plan: dict, store: ResultsStore, executor: cf.Executor | None = None, *, force: bool = False,
              registry=None, progress: bool = False, warn: Callable[[str], None] | None = None) -> SweepOutcome:
    """Run (or reuse) every unit a plan needs; store each as it finishes.

    Units already stored are reused (unless ``force``); a corrupt record is reported through ``warn``
    and recomputed.  A unit that raises, or whose worker dies, is recorded as failed (its record
    holds the error) and the sweep goes on.  Interrupting (``KeyboardInterrupt``) keeps what is
    stored; a later call resumes from it.
    """
    from benchsuite.plugins import default_registry

    registry = registry or default_registry()
    warn = warn or (lambda msg: print(f"warning: {msg}", file=sys.stderr))
    own_executor = executor is None
    executor = executor or make_executor("serial")
    if getattr(executor, "kind", "") == "serial":
        limit_blas_threads(1)
    planner = Planner(plan, registry)
    known: dict[str, Any] = {}
    failures: dict[str, tuple[dict, str]] = {}
    out = SweepOutcome(plan=plan, analysis=Analysis(plan=plan), known=known, failures=failures,
                       executor=getattr(executor, "describe", lambda: type(executor).__name__)())
    t_start = time.perf_counter()
    store.save_manifest(plan["case"]["name"], plan["solver"]["name"],
                        {"plan": plan, "status": "running", "provenance": provenance()})

    queue: list = []                 # (priority, seq, key)
    configs: dict[str, dict] = {}
    queued: set[str] = set()
    in_flight: dict[cf.Future, str] = {}
    suspects: list[str] = []         # units in flight when a worker died: rerun one at a time
    breaks: dict[str, int] = {}
    seq = itertools.count()
    work = {"done": 0.0, "total": 0.0}
    bar = _Progress(progress, f"sweep {plan['case']['name']}/{plan['solver']['name']}")

    def lookup(cfg: dict) -> Any:
        key = planner.key_of(cfg)
        if key in known:
            return known[key]
        if key in queued:
            return None
        if not force:
            try:
                rec = store.load(cfg)
            except CorruptResult as exc:
                out.corrupt.append(str(exc))
                warn(f"{exc}; recomputing")
                rec = None
            if rec is not None and rec.status != "failed":
                known[key] = rec
                out.reused += 1
                return rec
        return None

    def enqueue(cfg: dict) -> None:
        key = planner.key_of(cfg)
        if key in queued or key in known:
            return
        queued.add(key)
        configs[key] = cfg
        cost = _unit_cost(cfg, registry)
        work["total"] += cost
        prio = (0 if cfg["kind"] == "stability" else 1, -cost)
        heapq.heappush(queue, (prio, next(seq), key))

    said: set[str] = set()

    def finish(key: str, payload: Any, error: str | None = None) -> None:
        cfg = configs[key]
        for msg in (payload.get("warnings", []) if isinstance(payload, dict) else []):
            if msg not in said:
                said.add(msg)
                warn(msg)
        queued.discard(key)
        work["done"] += _unit_cost(cfg, registry)
        if error is None and isinstance(payload, dict) and not payload.get("failed"):
            meta = {**provenance(), "executor": out.executor}
            known[key] = store.save(cfg, payload["result"], payload.get("arrays"), meta)
            out.computed += 1
            bar.unit(f"{len(known)}/{len(known) + len(queued)} done: {unit_label(cfg)}: {outcome_text(payload['result'])}")
        else:
            err = error or (payload.get("error") if isinstance(payload, dict) else repr(payload))
            detail = payload.get("traceback", "") if isinstance(payload, dict) else ""
            failures[key] = (cfg, err)
            known[key] = store.save(cfg, {"status": "failed", "error": err, "traceback": detail},
                                    None, {**provenance(), "executor": out.executor})
            bar.unit(f"{len(known)}/{len(known) + len(queued)} done: {unit_label(cfg)}: failed: {err}")

    def broken_pool() -> None:
        """A worker died: every unit in flight is a suspect, to be rerun alone on a fresh pool."""
        for fut, k in list(in_flight.items()):
            in_flight.pop(fut)
            breaks[k] = breaks.get(k, 0) + 1
            if breaks[k] >= 2:
                finish(k, None, "worker process died while running this unit")
            else:
                suspects.append(k)
        executor.restart()

    def submit(key: str) -> None:
        fn = execute_unit
        if getattr(executor, "kind", "") == "serial" and registry is not default_registry():
            import functools

            fn = functools.partial(execute_unit, registry=registry)
        try:
            fut = executor.submit(fn, configs[key])
        except BrokenProcessPool:           # it broke between two submissions
            broken_pool()
            fut = executor.submit(fn, configs[key])
        in_flight[fut] = key

    def refresh() -> None:
        bar.update(done=len(known), known=len(known) + len(queued), reused=out.reused, failed=len(failures),
                   work_done=work["done"], work_total=work["total"])

    try:
        while True:
            an = planner.analyse(lookup)
            for cfg in an.needed:
                enqueue(cfg)
            out.analysis = an
            refresh()
            if not queue and not in_flight and not suspects:
                break
            capacity = 1 if suspects else max(1, int(getattr(executor, "n_workers", 1)))
            while len(in_flight) < capacity:
                if suspects:
                    if in_flight:
                        break
                    submit(suspects.pop(0))
                    break
                if not queue:
                    break
                _, _, key = heapq.heappop(queue)
                submit(key)
            if not in_flight:
                continue
            done, _ = cf.wait(list(in_flight), timeout=0.5, return_when=cf.FIRST_COMPLETED)
            broken = False
            for fut in done:
                try:
                    payload = fut.result()
                except BrokenProcessPool:
                    broken = True                       # handled below, with the rest of the pool's futures
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. dask's KilledWorker
                    finish(in_flight.pop(fut), None, f"{type(exc).__name__}: {exc}")
                    continue
                finish(in_flight.pop(fut), payload)
            if broken:
                broken_pool()
    except KeyboardInterrupt:
        for fut in in_flight:
            fut.cancel()
        raise
    finally:
        bar.close()
        if own_executor:
            executor.shutdown()
    out.wall_time_s = time.perf_counter() - t_start
    return out


def write_manifest(store: ResultsStore, outcome: SweepOutcome, command: str) -> Path:
    an = outcome.analysis
    plan = outcome.plan
    return store.save_manifest(plan["case"]["name"], plan["solver"]["name"], {
        "plan": plan, "status": "complete" if an.complete and not outcome.failures else "incomplete",
        "command": command, "provenance": provenance(), "executor": outcome.executor,
        "reference": an.reference, "wall_time_s": outcome.wall_time_s,
        "counts": {"total": outcome.total, "reused": outcome.reused, "computed": outcome.computed,
                   "failed": len(outcome.failures), "corrupt": len(outcome.corrupt)},
        "stability_limits": {s: {"limit": ss.scan.limit, "below": ss.scan.below, "status": ss.status}
                             for s, ss in an.stability.items()},
    })


def unit_label(cfg: dict) -> str:
    """``stability hlm4 N=75 V*=0.7``: which unit a configuration is."""
    s = f"{cfg['kind']} {cfg['scheme']} N={cfg['n_per_period']}"
    if cfg["kind"] == "stability":
        s += f" V*={cfg['vstar']:.6g}"
    return s


def outcome_text(result: dict) -> str:
    """``ok V*_f = 0.8304 (5 runs, 312 s)``: a finished unit's result in a few words."""
    text = str(result.get("status", "?"))
    vf = result.get("flutter_speed_index")
    if vf is not None:
        text += f" V*_f = {vf:.6g}"
    elif result.get("growth_rate") is not None and math.isfinite(result["growth_rate"]):
        text += f" growth {result['growth_rate']:.4g}"
    runs = result.get("runs") or []
    wall = sum(r.get("wall_time_s", 0.0) for r in runs) if runs else result.get("wall_time_s")
    extra = [f"{len(runs)} runs"] if runs else []
    if wall:
        extra.append(f"{wall:.3g} s")
    return text + (f" ({', '.join(extra)})" if extra else "")
