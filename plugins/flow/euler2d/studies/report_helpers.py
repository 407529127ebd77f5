"""What the ``euler2d`` studies' reports share: list options, seconds in a table, a headless pyplot."""

from __future__ import annotations

import math

from benchsuite.errors import SettingsError

__all__ = ["floats", "names", "pyplot", "seconds"]


def names(text: str, option: str) -> list[str]:
    """The words of a comma-separated option (``"coarse,medium"``); at least one."""
    out = [x.strip() for x in str(text).split(",") if x.strip()]
    if not out:
        raise SettingsError(f"option {option!r}: expected a comma-separated list, got {text!r}")
    return out


def floats(text: str, option: str) -> list[float]:
    """The numbers of a comma-separated option (``"0.75,0.81"``); at least one."""
    try:
        return [float(x) for x in names(text, option)]
    except ValueError:
        raise SettingsError(f"option {option!r}: expected comma-separated numbers, got {text!r}") from None


def seconds(x: float | None) -> str:
    """A wall time for a table: whole seconds, ``—`` where unknown."""
    return f"{x:.0f}" if x is not None and math.isfinite(x) else "—"


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (reports are written without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
