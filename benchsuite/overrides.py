"""``--set KEY=VALUE`` overrides and the case/solver set-up every command shares.

The command line, the sweep and the studies take a case, a flow solver and overrides the same way;
this is that one way, below the command line so that every layer may use it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from benchsuite.api import Case
from benchsuite.config import setting
from benchsuite.errors import UsageError
from benchsuite.plugins import default_registry
from benchsuite.simulate import resolve_case
from benchsuite.structure import structure_from_case

CASE_KEYS = ("mach", "vstar", "periods", "flutter_frequency", "n_per_period")


def apply_overrides(case: Case, solver_cls, items: list[str]) -> tuple[Case, dict]:
    """Apply ``--set KEY=VALUE`` items: solver settings, case keys, or ``[structure]`` parameters.

    ``solver.KEY`` / ``case.KEY`` / ``structure.KEY`` disambiguate; a bare key is looked up in that order.
    """
    solver_settings: dict[str, Any] = {}
    top: dict[str, Any] = {}
    struct = dict(case.structure)
    known_solver = set(solver_cls.settings_spec)
    known_struct = set(k for k in case.structure if k != "kind")
    for item in items:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE")
        key, value = (s.strip() for s in item.split("=", 1))
        scope, _, bare = key.rpartition(".")
        if scope not in ("", "solver", "case", "structure"):
            raise UsageError(f"--set {key!r}: prefix must be solver., case. or structure.")
        if scope in ("", "solver") and bare in known_solver:
            solver_settings[bare] = solver_cls.settings_spec[bare].coerce(bare, value)
        elif scope in ("", "case") and bare in CASE_KEYS:
            try:
                top[bare] = int(value) if bare == "n_per_period" else float(value)
            except ValueError:
                raise UsageError(f"--set {key}: expected a number, got {value!r}") from None
            if not math.isfinite(top[bare]):
                raise UsageError(f"--set {key}: must be a finite number, got {value!r}")
            if top[bare] <= 0 and bare != "mach":
                raise UsageError(f"--set {key}: must be positive, got {value!r}")
        elif scope in ("", "structure") and bare in known_struct:
            try:
                struct[bare] = float(value)
            except ValueError:
                raise UsageError(f"--set {key}: expected a number, got {value!r}") from None
            if not math.isfinite(struct[bare]):
                raise UsageError(f"--set {key}: must be a finite number, got {value!r}")
        else:
            known = sorted({f"solver.{k}" for k in known_solver} | {f"case.{k}" for k in CASE_KEYS}
                           | {f"structure.{k}" for k in known_struct})
            raise UsageError(f"--set {key!r}: not a setting of case {case.name!r} or solver {solver_cls.name!r}; known: {', '.join(known)}")
    new = dataclasses.replace(case, structure=struct, **top)
    if struct != case.structure:
        structure_from_case(new)
    return new, solver_settings


def setup_from_args(args) -> tuple[Case, Any, dict]:
    """The case, flow-solver class and solver settings a command's ``--case``, ``--solver`` and
    ``--set`` name (the case: flag > ``BENCHSUITE_CASE`` > ``[tool.benchsuite]`` > the command's default)."""
    reg = default_registry()
    case = resolve_case(args.case or setting("case", None, getattr(args, "case_default", "isogai-a")), reg)
    solver_name = args.solver or getattr(args, "solver_default", None) or case.default_solver
    solver_cls = reg.solver(solver_name)
    case, solver_settings = apply_overrides(case, solver_cls, args.set or [])
    return case, solver_cls, solver_settings
