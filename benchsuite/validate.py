"""Running validation studies (``benchsuite validate``): the harness side of :mod:`benchsuite.study`.

A study writes its report under ``<reports>/<study.out>/`` and keeps the units it computed beside it,
under ``units/<kind>/<key>.json`` (the same atomic, hash-keyed records as a sweep's store, without
time histories), so that a fresh clone rebuilds a committed report from its committed units without
recomputing: ``benchsuite validate NAME`` reuses every stored unit, ``--force`` recomputes them.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from benchsuite.api import resolve_settings
from benchsuite.errors import BenchsuiteError
from benchsuite.store import (ResultsStore, atomic_write_text, config_key, git_commit, json_safe, machine_info,
                              provenance)
from benchsuite.study import Study

#: Where studies' reports go when no ``--reports`` is named: the repository's committed evidence.
DEFAULT_REPORTS = "reports"


class UnitStore(ResultsStore):
    """A study's units: ``root/<kind>/<key>.json`` (a study's configurations name no case/solver pair)."""

    def record_path(self, config: dict) -> Path:
        return self.root / config["kind"] / f"{config_key(config)}.json"


def short_commit(commit: str) -> str:
    """A commit for a figure's title: 12 digits, and ``+dirty`` where the tree was (the report keeps it whole)."""
    return commit[:12] + ("+dirty" if commit.endswith("+dirty") else "")


def provenance_lines(command: str, commit: str) -> list[str]:
    """A report's header lines: the command, date, commit and machine that made it."""
    mi = machine_info()
    return [f"- Produced by: `{command}`",
            f"- Date: {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}",
            f"- Git commit: `{commit}`",
            f"- Machine: {mi['hostname']}, {mi['cores']} cores, {mi['cpu_model']} (Python {mi['python']}, numpy {mi['numpy']})"]


@dataclass
class Context:
    """The :class:`benchsuite.study.StudyContext` the harness hands a study."""

    out: Path
    options: dict[str, Any]
    force: bool = False
    command: str = "benchsuite validate"
    commit: str = field(default_factory=git_commit)
    quiet: bool = False
    reused: int = 0
    computed: int = 0

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.store = UnitStore(self.out / "units")

    def header(self, title: str) -> list[str]:
        return [f"# {title}", "", *provenance_lines(self.command, self.commit)]

    def write_text(self, name: str, text: str) -> Path:
        path = self.out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text)
        return path

    def save_figure(self, fig: Any, name: str, title: str, dpi: int = 110) -> Path:
        import matplotlib.pyplot as plt

        fig.suptitle(f"{title}\nmade by: {self.command}  @ {short_commit(self.commit)}", fontsize=9)
        fig.tight_layout()
        path = self.out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        return path

    def unit(self, kind: str, config: dict, compute: Callable[[], dict]) -> dict:
        cfg = {**config, "kind": kind}
        if not self.force:
            rec = self.store.load(cfg)          # a corrupt record raises CorruptResult: recompute it
            if rec is not None:
                self.reused += 1
                return dict(rec.result, reused=True)
        t0 = time.perf_counter()
        result = dict(compute())
        result.setdefault("unit_wall_time_s", time.perf_counter() - t0)
        result.pop("reused", None)
        self.store.save(cfg, result, meta=provenance())
        self.computed += 1
        # what a later run reads back: the same plain JSON (numpy numbers as Python ones, NaN as None)
        return dict(json.loads(json.dumps(json_safe(result))), reused=False)

    def progress(self, message: str) -> None:
        if not self.quiet:
            print(message, file=sys.stderr, flush=True)


def run_study(study: Study, reports: str | Path | None = None, options: dict | None = None, *, force: bool = False,
              command: str = "benchsuite validate", quiet: bool = False) -> tuple[dict, Context]:
    """Run one study into ``<reports>/<study.out>``; returns its summary and the context it ran in."""
    opts = resolve_settings(f"study {study.name!r}", study.options, options or {})
    root = Path(reports if reports is not None else DEFAULT_REPORTS)
    if root.exists() and not root.is_dir():
        raise BenchsuiteError(f"--reports {root}: not a directory")
    ctx = Context(out=root / study.out, options=opts, force=force, command=command, quiet=quiet)
    summary = study.run(ctx) or {}
    return summary, ctx
