"""The framework's layers point down only, with no circles (DESIGN.md, "Layers").

cli  >  harness (sweep, store, executors, report, validate)  >  runs (simulate, analysis, flutter, ...)
     >  core (errors, api, structure, plugins, hookspecs, config, ...)

Every import of a ``benchsuite`` module is found by walking the source (function-level imports
included, ``if TYPE_CHECKING:`` blocks excluded, since they never run); a module may import its own
layer or one below, the import graph has no cycle, the framework never imports a plugin, and a
plugin imports only the core and the runs layer (the harness hands studies what they need).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {
    "core": {"__init__", "errors", "settings_spec", "api", "structure", "plugins", "hookspecs", "config", "startup", "study",
             "provenance", "progress"},
    "runs": {"simulate", "analysis", "flutter", "search_runs", "boundary", "verification", "overrides", "convergence",
             "linear_stability", "pencil", "resume"},
    "harness": {"sweep", "store", "executors", "report", "validate"},
    "cli": {"cli"},
}
RANK = {name: rank for rank, names in enumerate(LAYERS.values()) for name in names}


def _module_name(path: Path, package_root: Path, package: str) -> str:
    rel = path.relative_to(package_root).with_suffix("")
    parts = [package, *rel.parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(path: Path, module: str) -> set[str]:
    """The absolute names of every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    out: set[str] = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


def _graph(package_dir: Path, package: str) -> dict[str, set[str]]:
    return {_module_name(p, package_dir, package): _imports(p, _module_name(p, package_dir, package))
            for p in sorted(package_dir.rglob("*.py"))}


FRAMEWORK = _graph(ROOT / "benchsuite", "benchsuite")
PLUGINS = _graph(ROOT / "plugins", "benchsuite_plugins")


def _top(module: str) -> str:
    """``benchsuite.sweep.plan`` -> ``sweep``; the framework's layer unit."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _framework_targets(names: set[str]) -> set[str]:
    """The framework modules among imported names (``from pkg import name`` adds ``pkg.name``, which
    counts only where it is a module)."""
    return {n for n in names if n in FRAMEWORK}


def test_every_framework_module_has_a_layer():
    missing = sorted({_top(m) for m in FRAMEWORK} - set(RANK))
    assert not missing, f"modules with no layer in tests/test_layers.py: {missing}"


def test_imports_point_down_only():
    upward = []
    for mod, names in FRAMEWORK.items():
        for target in _framework_targets(names):
            if RANK[_top(target)] > RANK[_top(mod)]:
                upward.append(f"{mod} ({_top(mod)}) imports {target} ({_top(target)})")
    assert not upward, "\n".join(upward)


def test_no_import_cycles():
    graph = {m: {t for t in _framework_targets(n) if t != m} for m, n in FRAMEWORK.items()}
    # a package's __init__ importing its own submodules is how a package re-exports: not a cycle
    graph = {m: {t for t in ts if not t.startswith(m + ".")} for m, ts in graph.items()}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def dfs(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                dfs(nxt, stack)
        stack.pop()
        state[node] = 2

    for m in sorted(graph):
        if m not in state:
            dfs(m, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_the_framework_never_imports_a_plugin():
    bad = [f"{m} imports {n}" for m, names in FRAMEWORK.items() for n in names if n.startswith("benchsuite_plugins")]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("plugin", sorted(PLUGINS))
def test_plugins_import_only_the_core_and_the_runs_layer(plugin):
    bad = [t for t in _framework_targets(PLUGINS[plugin]) if RANK[_top(t)] > RANK["simulate"]]
    assert not bad, f"{plugin} imports the harness or the cli: {sorted(bad)}"


def test_the_walk_sees_function_level_imports_and_skips_type_checking(tmp_path):
    """The checker itself: an import inside a function counts; one under TYPE_CHECKING does not."""
    src = tmp_path / "mod.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import benchsuite.cli\n"
                   "def f():\n    from benchsuite import sweep\n")
    names = _imports(src, "benchsuite.mod")
    assert "benchsuite.sweep" in names and "benchsuite.cli" not in names
