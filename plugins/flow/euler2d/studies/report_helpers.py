"""What the ``euler2d`` studies' reports share: list options, seconds in a table, a headless pyplot."""

from __future__ import annotations

import math

from benchsuite.study import floats, names  # the framework's list options, kept here for the studies' imports

__all__ = ["floats", "names", "pyplot", "seconds"]


def seconds(x: float | None) -> str:
    """A wall time for a table: whole seconds, ``—`` where unknown."""
    return f"{x:.0f}" if x is not None and math.isfinite(x) else "—"


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (reports are written without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
