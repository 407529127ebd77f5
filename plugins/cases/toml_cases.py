"""Cases from TOML files: every ``*.toml`` of the ``cases/`` directory becomes a :class:`Case`.

Format (see ``cases/typical-section.toml``)::

    name = "typical-section"          # unique kebab-case name
    title = "..."
    default_solver = "theodorsen"
    mach = 0.0
    vstar = 0.5                       # default flutter speed index of a run
    periods = 20                      # default flutter periods of a run
    n_per_period = 100                # default steps per flutter period N
    flutter_frequency = 0.3           # optional: omega_f / omega_ref fixing dt = T_flutter / N
    airfoil = "naca64a010"            # optional: for solvers that build a mesh
    [structure]                       # kind = "typical-section" (a, x_alpha, r_alpha2, omega_ratio, mu)
    [perturbation]                    # q0 = [...], qdot0 = [...]
    [solver.<name>]                   # default settings of one flow solver for this case
    [reference.<name>]                # reference flutter point of one flow solver: flutter_speed_index,
                                      # flutter_frequency (omega_f / omega_ref), source
    [published]                       # what a publication reports, for the reports to print beside
                                      # benchsuite's results: source, notes (a list of statements a
                                      # sweep report prints), stability_source (where the limits come
                                      # from, if not the source), [published.stability_limits]
                                      # (scheme = "smallest stable N as the text states it"),
                                      # [[published.flutter_points]] (an experiment's flutter points:
                                      # mach, mu, flutter_speed_index, frequency_ratio = omega_f /
                                      # omega_ref; optional density kg/m^3, speed m/s, source)
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path

from benchsuite.api import BenchsuiteError, Case
from benchsuite.hookspecs import hookimpl

REQUIRED = {"name": str, "default_solver": str, "mach": (int, float), "vstar": (int, float), "structure": dict}
OPTIONAL = {
    "title": str, "periods": (int, float), "n_per_period": int, "flutter_frequency": (int, float), "airfoil": str,
    "perturbation": dict, "solver": dict, "reference": dict, "published": dict,
}


class CaseFileError(BenchsuiteError):
    """A malformed or incomplete case file."""


def load_case(path: str | Path) -> Case:
    """Read one case TOML; errors name the file, the key and what was expected."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise CaseFileError(f"{path}: no such case file") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(f"{path}: not valid TOML ({exc})") from None
    for key, kind in REQUIRED.items():
        if key not in data:
            raise CaseFileError(f"{path}: missing key {key!r} (expected {_kind_name(kind)})")
    for key, value in data.items():
        kind = REQUIRED.get(key) or OPTIONAL.get(key)
        if kind is None:
            known = ", ".join(sorted({**REQUIRED, **OPTIONAL}))
            raise CaseFileError(f"{path}: unknown key {key!r} (known: {known})")
        if isinstance(value, bool) or not isinstance(value, kind):
            raise CaseFileError(f"{path}: key {key!r} should be {_kind_name(kind)}, got {value!r}")
    for key in ("mach", "vstar", "periods", "flutter_frequency", "n_per_period"):
        if key in data and not math.isfinite(data[key]):
            raise CaseFileError(f"{path}: key {key!r} must be a finite number, got {data[key]!r}")
        if key in data and (data[key] < 0 or (key != "mach" and data[key] == 0)):
            raise CaseFileError(f"{path}: key {key!r} must be positive, got {data[key]!r}")
    pert = data.get("perturbation", {})
    for key, value in pert.items():
        if key not in ("q0", "qdot0") or not isinstance(value, list) or not all(isinstance(v, (int, float)) for v in value):
            raise CaseFileError(f"{path}: [perturbation] key {key!r} should be q0 or qdot0, a list of numbers")
    case = Case(
        name=data["name"], title=data.get("title", ""), structure=dict(data["structure"]),
        mach=float(data["mach"]), default_solver=data["default_solver"], vstar=float(data["vstar"]),
        flutter_frequency=float(data["flutter_frequency"]) if "flutter_frequency" in data else None,
        periods=float(data.get("periods", 20.0)), n_per_period=int(data.get("n_per_period", 100)),
        perturbation=dict(pert), airfoil=data.get("airfoil"),
        solver_settings={k: dict(v) for k, v in data.get("solver", {}).items()},
        references=_references(path, data.get("reference", {})), published=_published(path, data.get("published", {})),
        source=str(path),
    )
    from benchsuite.structure import structure_from_case

    try:
        structure_from_case(case)
    except BenchsuiteError as exc:
        raise CaseFileError(f"{path}: {exc}") from None
    return case


def _references(path, table: dict) -> dict:
    out = {}
    for solver, ref in table.items():
        if not isinstance(ref, dict):
            raise CaseFileError(f"{path}: [reference.{solver}] should be a table")
        for key, value in ref.items():
            if key in ("flutter_speed_index", "flutter_frequency"):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
                    raise CaseFileError(f"{path}: [reference.{solver}] key {key!r} should be a positive number, got {value!r}")
            elif key != "source":
                raise CaseFileError(f"{path}: [reference.{solver}] unknown key {key!r} (flutter_speed_index, flutter_frequency, source)")
        out[solver] = dict(ref)
    return out


FLUTTER_POINT_KEYS = ("mach", "mu", "flutter_speed_index", "frequency_ratio")
FLUTTER_POINT_OPTIONAL = ("density", "speed", "source")


def _published(path, table: dict) -> dict:
    for key, value in table.items():
        if key in ("source", "stability_source"):
            ok = isinstance(value, str)
        elif key == "notes":
            ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
        elif key == "stability_limits":
            ok = isinstance(value, dict) and all(isinstance(v, str) for v in value.values())
        elif key == "flutter_points":
            _flutter_points(path, value)
            continue
        elif key == "natural_frequencies_hz":
            ok = isinstance(value, dict) and all(
                isinstance(v, list) and v and all(not isinstance(f, bool) and isinstance(f, (int, float)) and f > 0
                                                  for f in v) for v in value.values())
        else:
            raise CaseFileError(f"{path}: [published] unknown key {key!r} (source, stability_source, notes, "
                                "stability_limits, flutter_points, natural_frequencies_hz)")
        if not ok:
            raise CaseFileError(f"{path}: [published] key {key!r} should be "
                                + {"notes": "a list of strings",
                                   "natural_frequencies_hz": "a table of lists of positive numbers (set = [Hz, ...])"
                                   }.get(key, "a string" if key.endswith("source") else
                                         "a table of strings (scheme = \"as stated\")"))
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in table.items()}
    if "flutter_points" in out:
        out["flutter_points"] = [dict(p) for p in out["flutter_points"]]
    return out


def _flutter_points(path, points) -> None:
    """``[[published.flutter_points]]``: a list of tables, each with the positive numbers of
    :data:`FLUTTER_POINT_KEYS` (``mach`` may be 0) and optionally ``density``, ``speed``, ``source``."""
    where = f"{path}: [[published.flutter_points]]"
    if not isinstance(points, list) or not points or not all(isinstance(p, dict) for p in points):
        raise CaseFileError(f"{where} should be a list of tables (one [[published.flutter_points]] per point)")
    for n, point in enumerate(points, 1):
        missing = [k for k in FLUTTER_POINT_KEYS if k not in point]
        if missing:
            raise CaseFileError(f"{where} point {n} lacks {missing[0]!r} (each needs {', '.join(FLUTTER_POINT_KEYS)})")
        for key, value in point.items():
            if key == "source":
                if not isinstance(value, str):
                    raise CaseFileError(f"{where} point {n} key 'source' should be a string")
            elif key in FLUTTER_POINT_KEYS or key in FLUTTER_POINT_OPTIONAL:
                if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0 or (value == 0 and key != "mach"):
                    raise CaseFileError(f"{where} point {n} key {key!r} should be a positive number, got {value!r}")
            else:
                known = ", ".join(FLUTTER_POINT_KEYS + FLUTTER_POINT_OPTIONAL)
                raise CaseFileError(f"{where} point {n}: unknown key {key!r} (known: {known})")


def _kind_name(kind) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    names = {str: "a string", int: "a number", float: "a number", dict: "a table"}
    return " or ".join(sorted({names[k] for k in kinds}))


def case_dir() -> Path:
    return Path(str(resources.files("benchsuite_cases")))


@hookimpl
def benchsuite_cases():
    return [load_case(p) for p in sorted(case_dir().glob("*.toml"))]


@hookimpl(trylast=True)
def benchsuite_case_from_file(path: str):
    """Any case file no other plugin reads is taken for TOML (errors name the file and the key)."""
    return load_case(path)
