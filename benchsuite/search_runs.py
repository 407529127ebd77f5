"""One run of a flutter search: what a search (or a stability unit) keeps of it."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["RUN_KEYS", "FlutterRun", "run_summary"]


# -- one run of a search ------------------------------------------------------------------------------
def _identify(resp) -> tuple[float, float]:
    """``(growth_rate, frequency)`` of a response, NaN where it cannot be identified (too short)."""
    if len(resp.t) < 16:
        return math.nan, math.nan
    try:
        ident = resp.identify()
    except (ValueError, np.linalg.LinAlgError):
        return math.nan, math.nan
    return float(ident.growth_rate), float(ident.frequency)


#: The keys of :func:`run_summary`: what a search's ``runs`` hold of each run.
RUN_KEYS = ("vstar", "status", "reason", "growth_rate", "frequency", "steps", "fluid_solves", "startup_fluid_solves",
            "pseudo_iterations", "wall_time_s", "cpu_time_s", "fluid_wall_time_s", "threads")


def run_summary(resp, cpu: float) -> dict:
    """What a search (or a stability unit) keeps of one run: the identified mode, counters, timings."""
    g, w = _identify(resp)
    return {"vstar": resp.vstar, "status": resp.status, "reason": resp.reason, "growth_rate": g, "frequency": w,
            "steps": len(resp.t) - 1, "fluid_solves": resp.fluid_solves, "startup_fluid_solves": resp.startup_fluid_solves,
            "pseudo_iterations": resp.pseudo_iterations, "wall_time_s": resp.wall_time_s, "cpu_time_s": cpu,
            "fluid_wall_time_s": resp.fluid_wall_time_s, "threads": getattr(resp, "threads", 1)}


@dataclass
class FlutterRun:
    """One run of a search: ``search_growth_rate`` is what the root-finder saw (a diverged run's is
    positive); the rest is :func:`run_summary`."""

    vstar: float
    growth_rate: float
    frequency: float
    status: str
    search_growth_rate: float
    reason: str = ""
    steps: int = 0
    fluid_solves: int = 0
    startup_fluid_solves: int = 0
    pseudo_iterations: int = 0
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    fluid_wall_time_s: float = 0.0
    threads: int = 1

    @classmethod
    def from_dict(cls, d: dict) -> "FlutterRun":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

