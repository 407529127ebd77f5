"""A sweep's plan and its units' configurations: what determines every result, as plain JSON-able data.

:func:`make_plan` checks the command's input (schemes, the list of N, tables, periods, the stability
parameters) before anything runs; :func:`flutter_config` and :func:`stability_config` are the
configurations of the units the planner asks for (their hash is the unit's key in the store).
"""

from __future__ import annotations

import math

from benchsuite.api import BenchsuiteError, Case
from benchsuite.flutter import DEFAULT_SEARCH
from benchsuite.structure import initial_state


PAPER_N = (40, 75, 100, 200, 600, 1800, 3600)
TABLES = ("convergence", "stability", "cost")
DEFAULT_STABILITY = {"fraction": 0.9, "periods": 10.0, "tolerance": 0.5, "damping_tolerance": 1.0,
                     "grid_ratio": 1.5}
HISTORY_SAMPLES_PER_PERIOD = 200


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


def case_from_config(cfg: dict, solver: str, vstar: float = 1.0, source: str | None = None,
                     registry=None) -> Case:
    """The case a unit's configuration describes.  ``source`` is the case file it came from, where the
    files its structure names (a modal wing's ``mode_shapes``) are found; by default the registered case
    of the same name that names the same files (:func:`case_source`)."""
    extra = {"references": dict(cfg["references"])} if cfg.get("references") else {}
    source = source or case_source(cfg, registry)
    return Case(name=cfg["name"], structure=dict(cfg["structure"]), mach=cfg["mach"], default_solver=solver,
                vstar=vstar, flutter_frequency=cfg.get("flutter_frequency"), perturbation=dict(cfg.get("perturbation") or {}),
                airfoil=cfg.get("airfoil"), source=source, **extra)


#: ``[structure]`` keys that name files beside the case file
FILE_KEYS = ("mode_shapes",)


def case_source(cfg: dict, registry=None) -> str | None:
    """The file of the registered case named ``cfg["name"]`` where its structure names the same files
    as ``cfg`` does (so a worker, on this machine or another with the package, finds them), else
    ``None``.  A configuration holds no path: its key must be the same on every machine."""
    from benchsuite.plugins import default_registry

    try:
        case = (registry or default_registry()).case(cfg["name"])
    except Exception:           # not a registered case (a TOML given by its path): the plan's case_source
        return None
    same = all(case.structure.get(k) == cfg["structure"].get(k) for k in FILE_KEYS)
    return case.source if same else None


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
              stability: dict | None = None, search_start: float | None = None, seed: str | None = None,
              registry=None) -> dict:
    """A sweep plan: everything that determines its results, as plain JSON-able data.

    ``search_start`` is the V* where every flutter search starts; by default the case's reference
    flutter speed for the solver (else the case's V*).  A start near the root saves a search about two
    runs; it changes the units (their ``vstar_guess``), not the reference the errors are taken from.

    ``seed``: ``"start"`` (the default) starts every search there; ``"coarser"`` starts each scheme's
    search at an N from its roots at the coarser N (:meth:`~benchsuite.sweep.planner.Planner.seed`),
    so that a scheme whose root moves with N (a first-order one) is searched near where it is now.
    A search at a finer N then waits for the coarser ones; one stored (and not failed), or begun,
    from the start is kept (:func:`~benchsuite.sweep.planner.kept_searches`).

    Bad input (unknown scheme or table, empty N list, N below a scheme's minimum, unknown solver
    setting) is a :class:`BenchsuiteError` raised before anything runs or is stored.
    """
    from benchsuite.api import keyed_settings
    from benchsuite.plugins import default_registry

    registry = registry or default_registry()
    solver_name = solver or case.default_solver
    solver_cls = registry.solver(solver_name)
    settings = keyed_settings(f"flow solver {solver_name!r}", solver_cls.settings_spec,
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
    if seed not in (None, "start", "coarser"):
        raise BenchsuiteError(f"--seed must be 'start' or 'coarser', got {seed!r}")
    q0, qd0 = initial_state(case)
    extra = {} if search_start is None else {"search_start": float(search_start)}
    if seed == "coarser":
        extra["seed"] = "coarser"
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
        "case_source": case.source,         # where the files the structure names are (in no unit's configuration)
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
