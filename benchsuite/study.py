"""Validation studies: what a plugin registers through ``benchsuite_studies`` and what it is handed.

A *study* is a validation run of a flow solver or a case (the AGARD CT5 pitching loops, a steady grid
convergence, a mesh-quality report, a flutter boundary across Mach) that writes a report.  A plugin
registers :class:`Study` objects; ``benchsuite validate`` lists them and runs one, handing its
``run`` a :class:`StudyContext` that owns everything the harness knows how to do: the report folder,
stored and resumable units (``--force`` recomputes), the provenance header, atomic writes and
figures.  So a study imports only the framework's public API (this module, :mod:`benchsuite.api`,
:mod:`benchsuite.simulate`, :mod:`benchsuite.flutter`, :mod:`benchsuite.analysis`,
:mod:`benchsuite.convergence`, :mod:`benchsuite.boundary`), never the harness's internals or the
command line.  :func:`names` and :func:`floats` parse the list options studies take.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

from benchsuite.api import Setting
from benchsuite.errors import SettingsError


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


class StudyContext(Protocol):
    """What the harness hands a study's ``run`` (see :mod:`benchsuite.validate` for the implementation)."""

    out: Path                 # the report folder (created)
    options: dict[str, Any]   # the study's options, resolved against Study.options
    force: bool               # recompute stored units
    command: str              # the command line that runs the study, for the report header
    commit: str               # the git commit of the code

    def header(self, title: str) -> list[str]:
        """A markdown title and the provenance lines (command, commit, machine, date)."""

    def write_text(self, name: str, text: str) -> Path:
        """Write ``out/name`` atomically."""

    def save_figure(self, fig: Any, name: str, title: str, dpi: int = 110) -> Path:
        """Title a matplotlib figure with the provenance, save it as ``out/name`` and close it."""

    def unit(self, kind: str, config: dict, compute: Callable[[], dict]) -> dict:
        """The stored result of ``config`` (under ``out/units/<kind>/``, keyed by its hash), computed
        by ``compute()`` and stored first where absent or ``force``; ``result["reused"]`` says which."""

    def progress(self, message: str) -> None:
        """One line of progress on stderr."""


@dataclass(frozen=True)
class Study:
    """One validation study.

    Attributes
    ----------
    name : str
        Unique kebab-case name (``euler2d-ct5``).
    description : str
        One line for ``benchsuite validate --list``.
    run : callable
        ``run(ctx) -> dict``: does the study, writes its report through ``ctx``, returns a summary
        (the figures the report quotes) for ``--json``.
    out : str
        Default report folder, relative to the reports root (``agard-ct5/euler2d``).
    solver : str
        The flow solver it validates (``""``: none in particular).
    options : dict of Setting
        The study's own options (``--set KEY=VALUE``).
    cost : str
        A rough cost, as measured (``"about 1.5 min"``), for the listing.
    """

    name: str
    description: str
    run: Callable[[StudyContext], dict | None]
    out: str
    solver: str = ""
    options: dict[str, Setting] = field(default_factory=dict)
    cost: str = ""
