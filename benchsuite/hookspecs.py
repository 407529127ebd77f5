"""Every hook of benchsuite, in one module (pytest's ``hookspec.py``).

A plugin is any module or object with functions of these names decorated by
``benchsuite.hookspecs.hookimpl``; third-party packages register one through the entry-point group
``benchsuite``.  Pluggy lets an implementation take fewer arguments than its spec, so the hooks can
grow without breaking plugins.
"""

from __future__ import annotations

import pluggy

PROJECT = "benchsuite"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def benchsuite_schemes() -> list:
    """Return a list of :class:`benchsuite.api.CouplingScheme` subclasses, each with a unique ``name``."""


@hookspec
def benchsuite_flow_solvers() -> list:
    """Return a list of :class:`benchsuite.api.FlowSolver` subclasses, each with a unique ``name``."""


@hookspec
def benchsuite_cases() -> list:
    """Return a list of :class:`benchsuite.api.Case` objects, each with a unique ``name``."""


@hookspec
def benchsuite_studies() -> list:
    """Return a list of :class:`benchsuite.api.Study` objects (validation studies of a flow solver or
    a case), each with a unique ``name``; ``benchsuite validate`` lists and runs them."""


@hookspec(firstresult=True)
def benchsuite_case_from_file(path: str):
    """Return the :class:`benchsuite.api.Case` of a case file at ``path`` if this plugin reads its
    format, else ``None`` (the first plugin that answers wins)."""
