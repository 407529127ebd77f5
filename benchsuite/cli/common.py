"""What every command of the ``benchsuite`` command line shares: the parser class, the consoles, a lazy
progress bar, positive-number option types, the common options, the summary table, the command that ran."""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

from benchsuite.api import Case
from benchsuite.config import setting
from benchsuite.errors import UsageError


#: Where ``sweep``, ``report`` and ``validate`` write when no ``--reports`` is named: a working folder
#: (ignored by git), never the repository's committed evidence under ``reports/``, which is
#: regenerated only when ``--reports reports`` is named.
DEFAULT_REPORTS = "out/reports"
#: The results store of ``sweep`` and ``report`` when no ``--results`` is named (ignored by git).
DEFAULT_RESULTS = "results"


def output_dir(path: str | Path, what: str) -> Path:
    """``path`` checked as a directory this process can write (it, or the nearest folder above it that
    exists, takes a probe file), before any work, without creating it (a command that then fails on
    other input leaves nothing behind); else a one-line :class:`~benchsuite.errors.UsageError`
    naming ``what`` (the option or variable)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{what} {p}: exists and is not a directory")
    probe_in = p
    while not probe_in.exists():
        probe_in = probe_in.parent
    if not probe_in.is_dir():
        raise UsageError(f"{what} {p}: {probe_in} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=probe_in, prefix=".benchsuite-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"{what} {p}: cannot write there ({exc.strerror or exc})") from None
    return p


def check_cache_dir() -> Path:
    """``$BENCHSUITE_CACHE_DIR`` (or the default cache) as a writable directory, or a one-line error."""
    from benchsuite.config import cache_dir

    env = os.environ.get("BENCHSUITE_CACHE_DIR")
    if env:
        return output_dir(env, "BENCHSUITE_CACHE_DIR")    # the cache creates it when it first writes
    try:
        return output_dir(cache_dir(), "the cache directory")
    except OSError as exc:
        raise UsageError(f"the cache directory: {exc}") from None


#: ``--set``'s help, where every command has it: what the keys are and where they are listed.
SET_HELP = ("override a setting (repeatable): a flow solver's (listed by `benchsuite list solvers`), a case key "
            "(mach, vstar, periods, n_per_period, flutter_frequency) or a [structure] key of the case file; "
            "solver., case. or structure. prefixes disambiguate")


class Parser(argparse.ArgumentParser):
    """An argparse parser whose own errors are a :class:`~benchsuite.errors.UsageError` (one line, exit 2),
    a mistyped subcommand with the closest one."""

    def error(self, message):  # argparse's own errors: one line, exit 2
        import difflib
        import re

        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = re.findall(r"'([^']*)'", m.group(2))
            close = difflib.get_close_matches(m.group(1), choices, n=1)
            if close:
                message += f"; did you mean {close[0]!r}?"
        raise UsageError(f"{self.prog}: {message}")


def console(stderr: bool = False):
    """A rich console on stdout (tables) or stderr (progress, warnings, errors) that wraps nothing."""
    from rich.console import Console

    con = Console(stderr=stderr, soft_wrap=True)
    if not con.is_terminal:     # a log or a pipe: rich would cut tables to 80 columns
        con = Console(stderr=stderr, soft_wrap=True, width=max(con.width, 200))
    return con


def registry():
    """The default registry of schemes, flow solvers, cases and studies (imported when a command needs it)."""
    from benchsuite.plugins import default_registry

    return default_registry()


def scheme_and_n(args, case: Case) -> tuple[str, int]:
    """The scheme (flag > BENCHSUITE_SCHEME > default hlm4) and N (flag > the case's), checked."""
    scheme = args.scheme or setting("scheme", None, "hlm4")
    scheme_cls = registry().scheme(scheme)
    n = args.n_per_period or case.n_per_period
    if n < scheme_cls.min_steps_per_period:
        raise UsageError(f"--n-per-period {n} is below scheme {scheme!r}'s minimum of {scheme_cls.min_steps_per_period}")
    return scheme, n


class LazyProgress:
    """Progress on stderr: in a terminal a rich bar that appears only for work longer than a second;
    in a log (stderr not a terminal) one line every ``LINE_EVERY`` of the work, also after a second."""

    LINE_EVERY = 0.1

    def __init__(self, description: str, enabled: bool = True):
        self.description, self.enabled = description, enabled
        self.t0 = time.perf_counter()
        self.progress = None
        self.task = None
        self.terminal = sys.stderr.isatty()
        self._next_line = self.LINE_EVERY
        self.detail = ""

    def step(self, done: int, total: int, E, counters) -> None:
        """``simulate``'s ``on_step``: the bar, with the flow's work and the generalised coordinates."""
        n = len(E) // 2
        q = ", ".join(f"{x:+.3e}" for x in E[:n])
        self.detail = (f"{counters.fluid_solves} fluid solves, {counters.pseudo_iterations} pseudo-iterations, "
                       f"q = [{q}]")
        self(done, total)

    def __call__(self, done: float, total: float) -> None:
        if not self.enabled:
            return
        if not self.terminal:
            if total and done / total >= self._next_line - 1e-12 and time.perf_counter() - self.t0 >= 1.0:
                while done / total >= self._next_line - 1e-12:
                    self._next_line += self.LINE_EVERY
                print(f"benchsuite: {self.description}: step {done:.0f}/{total:.0f} ({100 * done / total:.0f} %, "
                      f"{time.perf_counter() - self.t0:.0f} s){'; ' + self.detail if self.detail else ''}",
                      file=sys.stderr, flush=True)
            return
        if self.progress is None:
            if time.perf_counter() - self.t0 < 1.0:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self.progress = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed:.0f}/{task.total:.0f}"),
                                     TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("{task.fields[detail]}"),
                                     console=console(stderr=True), transient=True)
            self.progress.start()
            self.task = self.progress.add_task(self.description, total=total, detail="")
        self.progress.update(self.task, completed=done, total=total, detail=self.detail)

    def close(self):
        if self.progress is not None:
            self.progress.stop()


def positive(kind: Callable, name: str):
    """An argparse ``type`` that converts with ``kind`` and accepts finite positive values only."""
    def conv(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (v > 0) or (isinstance(v, float) and not math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name} must be positive, got {text!r}")
        return v

    return conv


def add_common(p: argparse.ArgumentParser, scheme: bool = True) -> None:
    """The options of ``run`` and ``flutter``: case, solver, scheme, N, periods, ``--set`` and ``--json``."""
    p.add_argument("--case", help="registered case name or path of a case TOML (default: isogai-a)")
    p.add_argument("--solver", help="flow solver (default: the case's)")
    if scheme:
        p.add_argument("--scheme", default=None, help="coupling scheme (default: hlm4)")
    p.add_argument("--n-per-period", type=positive(int, "--n-per-period"), help="steps per flutter period N (default: the case's)")
    p.add_argument("--periods", type=positive(float, "--periods"), help="flutter periods to simulate (default: the case's)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help=SET_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")


def print_summary(title: str, summary: dict) -> None:
    """A two-column table of quantities and values on stdout (floats to six digits)."""
    from rich.table import Table

    t = Table(title=title, show_header=True)
    t.add_column("quantity")
    t.add_column("value")
    for k, v in summary.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        t.add_row(k, str(v))
    console().print(t)


def command_line(fallback: str) -> str:
    """The command running, from ``sys.argv`` when that is the ``benchsuite`` command, else ``fallback``."""
    prog = Path(sys.argv[0]) if sys.argv and sys.argv[0] else Path("")
    if prog.name == "benchsuite" or (prog.name == "__main__.py" and prog.parent.name == "cli" and prog.parent.parent.name == "benchsuite"):
        return "benchsuite " + shlex.join(sys.argv[1:])
    return fallback


def canonical_command(name: str, args) -> str:
    """``benchsuite <name>`` with the options that were given (for callers that are not the console script)."""
    parts = ["benchsuite", name]
    for k, v in sorted(vars(args).items()):
        if k in ("func", "command", "verbose") or v in (None, False) or (isinstance(v, list) and not v):
            continue
        opt = "--" + k.replace("_", "-")
        if v is True:
            parts.append(opt)
        elif isinstance(v, list):
            for item in v:
                parts += [opt, str(item)]
        else:
            parts += [opt, str(v)]
    return shlex.join(parts)


def add_case_store_arguments(p) -> None:
    """``--case``, ``--solver``, ``--results`` and ``--reports``, shared by ``sweep`` and ``report``."""
    p.add_argument("--case", help="registered case name or case TOML (default: isogai-a)")
    p.add_argument("--solver", help="flow solver (default: the case's)")
    p.add_argument("--results", default=None, help=f"results store (default: {DEFAULT_RESULTS}/; the units go under "
                   "<case>/<solver>/ in it)")
    p.add_argument("--reports", default=None, help=f"reports directory (default: {DEFAULT_REPORTS}/, a working folder; "
                   "the files go under <case>/<solver>/ in it; name reports/ to regenerate the committed ones)")
