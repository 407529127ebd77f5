"""``benchsuite report``: the tables and figures of the latest sweep, from stored results only."""

from __future__ import annotations

import json
from pathlib import Path

from benchsuite import report
from benchsuite.cli.common import (DEFAULT_REPORTS, DEFAULT_RESULTS, add_case_store_arguments, canonical_command,
                                   command_line, console, output_dir)
from benchsuite.config import setting
from benchsuite.errors import ExitCode, UsageError
from benchsuite.plugins import default_registry
from benchsuite.simulate import resolve_case


def add_cli(subparsers) -> None:
    """Register ``report`` on the top-level parser's subparsers (its description: :mod:`benchsuite.report`'s first paragraph)."""
    p = subparsers.add_parser("report", help="tables and figures of the latest sweep, from stored results",
                              description=report.__doc__.split("\n\n")[0])
    add_case_store_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    p.set_defaults(func=cmd_report)


def cmd_report(args) -> int:
    reg = default_registry()
    case = resolve_case(args.case or setting("case", None, "isogai-a"), reg)
    solver = args.solver or case.default_solver
    reg.solver(solver)
    results = Path(setting("results", args.results, DEFAULT_RESULTS))
    if results.exists() and not results.is_dir():
        raise UsageError(f"--results {results}: exists and is not a directory")
    reports = output_dir(setting("reports", args.reports, DEFAULT_REPORTS), "--reports")
    data = report.load(results, case.name, solver, reg)
    files = report.write_reports(data, reports, command=command_line(canonical_command("report", args)))
    if args.json:
        print(json.dumps({**report.as_json(data), "reports": [str(f) for f in files]}, default=float))
    else:
        report.print_tables(data)
    err = console(stderr=True)
    for c in data.corrupt:
        err.print(f"[yellow]corrupt, not used:[/] {c}", highlight=False)
    if not args.json:
        err.print(f"reports: {files[0].parent}", highlight=False)
    return ExitCode.FAILED if (data.missing or data.corrupt) else ExitCode.OK
