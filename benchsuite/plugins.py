"""The plugin manager: built-ins and third parties through one entry-point group, lookup by name.

Built-in plugins live in the ``benchsuite_plugins`` package and are registered through the same
``[project.entry-points.benchsuite]`` group a third-party package uses (tox, conda).  A name is
unique across every plugin of its kind: two plugins that register one name are an error naming both.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import pluggy

from benchsuite import hookspecs
from benchsuite.errors import BenchsuiteError

KINDS = {
    "schemes": "benchsuite_schemes",
    "solvers": "benchsuite_flow_solvers",
    "cases": "benchsuite_cases",
    "studies": "benchsuite_studies",
}
_SINGULAR = {"schemes": "scheme", "solvers": "flow solver", "cases": "case", "studies": "study"}


class UnknownNameError(BenchsuiteError):
    """A name no plugin registers."""


class DuplicateNameError(BenchsuiteError):
    """Two plugins register one name."""


def new_manager(load_entry_points: bool = True) -> pluggy.PluginManager:
    """A fresh plugin manager with the hook specifications, and the entry points loaded if asked."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    if load_entry_points:
        pm.load_setuptools_entrypoints(hookspecs.PROJECT)
    return pm


@dataclass
class Registry:
    """Everything the plugins of one manager register, by kind and name."""

    pm: pluggy.PluginManager
    _cache: dict[str, dict[str, Any]] = field(default_factory=dict)

    def items(self, kind: str) -> dict[str, Any]:
        """``{name: object}`` of one kind (``schemes``, ``solvers``, ``cases``); duplicates are an error."""
        if kind not in KINDS:
            raise UnknownNameError(f"unknown kind {kind!r}; known: {', '.join(KINDS)}")
        if kind in self._cache:
            return self._cache[kind]
        hook = getattr(self.pm.hook, KINDS[kind])
        out: dict[str, Any] = {}
        owner: dict[str, str] = {}
        for impl in hook.get_hookimpls():
            plugin_name = self.pm.get_name(impl.plugin) or repr(impl.plugin)
            for obj in impl.function() or []:
                name = getattr(obj, "name", None)
                if not isinstance(name, str) or not name:
                    raise BenchsuiteError(f"plugin {plugin_name!r} registers a {_SINGULAR[kind]} without a name")
                if name in out and out[name] is not obj:
                    raise DuplicateNameError(
                        f"{_SINGULAR[kind]} {name!r} is registered twice: by {owner[name]!r} and by {plugin_name!r}"
                    )
                out[name] = obj
                owner[name] = plugin_name
        self._cache[kind] = dict(sorted(out.items()))
        return self._cache[kind]

    def names(self, kind: str) -> list[str]:
        return list(self.items(kind))

    def get(self, kind: str, name: str) -> Any:
        """The object registered as ``name``; an unknown name lists the known ones and the closest."""
        items = self.items(kind)
        if name in items:
            return items[name]
        close = difflib.get_close_matches(name, list(items), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise UnknownNameError(
            f"unknown {_SINGULAR[kind]} {name!r}{hint}; known: {', '.join(items) or '(none)'}"
        )

    def scheme(self, name: str):
        return self.get("schemes", name)

    def solver(self, name: str):
        return self.get("solvers", name)

    def case(self, name: str):
        return self.get("cases", name)

    def study(self, name: str):
        return self.get("studies", name)

    def case_from_file(self, path: str):
        """The case of a case file, read by the first plugin that knows its format."""
        case = self.pm.hook.benchsuite_case_from_file(path=str(path))
        if case is None:
            raise BenchsuiteError(f"{path}: no plugin reads this case file")
        return case

    def invalidate(self) -> None:
        self._cache.clear()


@lru_cache(maxsize=1)
def default_registry() -> Registry:
    """The process-wide registry of every installed plugin."""
    return Registry(new_manager())
