"""The ``benchsuite`` command: argparse subcommands, rich output, exit codes (pytest, tox).

Progress goes to stderr, tables to stdout, ``--json`` prints one JSON object for machines.
Bad input is one line on stderr and exit code 2, never a traceback.  Each group of commands lives in
its own module (:mod:`~benchsuite.cli.run`: list, run, flutter, order; :mod:`~benchsuite.cli.validate`;
:mod:`~benchsuite.cli.sweep`; :mod:`~benchsuite.cli.report`) and registers its subparsers here;
:mod:`~benchsuite.cli.common` holds what they share.  Nothing below the command line imports it.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from benchsuite import __version__
from benchsuite.cli import report, run, sweep, validate
from benchsuite.cli.common import Parser, console
from benchsuite.errors import BenchsuiteError, ExitCode, SettingsError, UsageError

__all__ = ["ExitCode", "build_parser", "main"]


COMMANDS = (run, validate, sweep, report)   # each registers its subcommands, in this order


def build_parser() -> argparse.ArgumentParser:
    """The ``benchsuite`` parser with every command's subparser."""
    p = Parser(prog="benchsuite", description="Benchmark loosely coupled CFD-based flutter schemes.")
    p.add_argument("--version", action="version", version=f"benchsuite {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = p.add_subparsers(dest="command", parser_class=Parser)
    for module in COMMANDS:
        module.add_cli(sub)
    return p


def _show_progress_notes() -> None:
    """Show :mod:`benchsuite.progress` notes on stderr (once per process)."""
    from benchsuite.progress import LOGGER

    if not any(getattr(h, "benchsuite_progress", False) for h in LOGGER.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("benchsuite: %(message)s"))
        handler.benchsuite_progress = True
        LOGGER.addHandler(handler)
    LOGGER.setLevel(logging.INFO)
    LOGGER.propagate = False


def _terminated(signum, frame):
    """SIGTERM as an interrupt, so that ``kill`` of a command stops it as Ctrl-C does: the workers end,
    claims go, a sweep's piece is accounted.  (A command started in the background from a script runs
    with SIGINT ignored, as POSIX shells start background jobs; ``kill`` is how such a run is stopped.)"""
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    """Run the command ``argv`` names (default: ``sys.argv[1:]``); the exit code (:class:`ExitCode`)."""
    logging.basicConfig(level=logging.WARNING, format="benchsuite: %(message)s", stream=sys.stderr)
    err = console(stderr=True)
    # OpenBLAS's threads cost 3-5x on the tiny matrices of the schemes and the identification
    # (measured on this 2-core machine); the CFD solvers thread their own kernels.
    from benchsuite.executors import limit_blas_threads

    limit_blas_threads(1)
    before = None
    if threading.current_thread() is threading.main_thread():
        before = signal.signal(signal.SIGTERM, _terminated)
    try:
        return _main(argv, err)
    finally:
        if before is not None:
            signal.signal(signal.SIGTERM, before)


def _main(argv: list[str] | None, err) -> int:
    try:
        parser = build_parser()
        # a subcommand's unknown options reach the top-level parser, which would name itself alone:
        # name the subcommand, as argparse's other errors do
        args, extra = parser.parse_known_args(argv)
        if extra:
            words = list(sys.argv[1:] if argv is None else argv)
            command = getattr(args, "command", None)
            at = words.index(command) if command in words else len(words)
            after = all(x in words[at + 1:] for x in extra)  # leftovers after the subcommand are its own
            where = f"benchsuite {command}" if command and after else "benchsuite"
            raise UsageError(f"{where}: unrecognized arguments: {' '.join(extra)}")
        if args.verbose:
            logging.getLogger("benchsuite").setLevel(logging.INFO)
        if not getattr(args, "json", False):       # the phases of long work, one line each, on stderr
            _show_progress_notes()
        if not getattr(args, "func", None):
            parser.print_help()
            return ExitCode.USAGE_ERROR
        return int(args.func(args))
    except (BenchsuiteError, SettingsError) as exc:
        from rich.text import Text

        err.print(Text("error: ", style="red") + Text(str(exc)), highlight=False)
        return ExitCode.USAGE_ERROR
    except KeyboardInterrupt:
        err.print("interrupted")
        return ExitCode.INTERRUPTED

