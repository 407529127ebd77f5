"""``benchsuite sweep``: run (or resume) an N sweep, store its units, print its tables and write its reports."""

from __future__ import annotations

import json
import os
import time

from benchsuite import report, sweep
from benchsuite.cli.common import (SET_HELP, DEFAULT_REPORTS, DEFAULT_RESULTS, add_case_store_arguments, canonical_command,
                                   check_cache_dir, command_line, console, output_dir, positive)
from benchsuite.config import setting
from benchsuite.errors import ExitCode, UsageError
from benchsuite.executors import EXECUTORS, make_executor
from benchsuite.overrides import setup_from_args
from benchsuite.store import ResultsStore
from benchsuite.sweep.estimate import plan_sweep
from benchsuite.sweep.pieces import (PIECE_ENV, close_piece, close_stopped, log_piece, new_piece, piece_account,
                                     piece_start)
from benchsuite.sweep import DEFAULT_SEARCH, DEFAULT_STABILITY, PAPER_N, TABLES, make_plan, run_sweep, unit_label, write_manifest


def add_cli(subparsers) -> None:
    """Register ``sweep`` on the top-level parser's subparsers (its description: :mod:`benchsuite.sweep`'s first paragraph)."""
    p = subparsers.add_parser("sweep", help="N sweep per scheme: convergence, stability limits and cost tables",
                              description=sweep.__doc__.split("\n\n")[0])
    add_case_store_arguments(p)
    p.add_argument("--schemes", default=None, help="'all' (default) or a comma-separated list")
    p.add_argument("--n-per-period", default=None, metavar="N,N,...",
                   help=f"steps per flutter period (default: the paper's {','.join(map(str, PAPER_N))})")
    p.add_argument("--tables", default=None, metavar="T,T", help=f"tables to compute (default: {','.join(TABLES)})")
    p.add_argument("--periods", type=float, default=None, help="flutter periods of each run of a search (default: the case's)")
    p.add_argument("--search-start", type=float, default=None, metavar="V*",
                   help="where every flutter search starts (default: the case's reference V*_f for the solver)")
    p.add_argument("--seed", choices=("start", "coarser"), default=None,
                   help="where each flutter search starts: 'start' (default) at --search-start; 'coarser' at the "
                        "scheme's roots at the coarser N, moved on by its order (a finer N's search then waits for them)")
    p.add_argument("--xtol", type=positive(float, "--xtol"), default=None,
                   help=f"relative tolerance of each flutter search's root (default {DEFAULT_SEARCH['xtol']:g}; "
                        "a 3D solver's identified growth rates resolve a root to about 1e-4)")
    p.add_argument("--first-step", type=positive(float, "--first-step"), default=None,
                   help=f"each search's first relative bracketing step (default {DEFAULT_SEARCH['step']:g})")
    p.add_argument("--stability-periods", type=float, default=None, help=f"periods of a stability run (default {DEFAULT_STABILITY['periods']:g})")
    p.add_argument("--stability-fraction", type=float, default=None, help=f"sub-critical V*/V_f (default {DEFAULT_STABILITY['fraction']:g})")
    p.add_argument("--stability-tolerance", type=float, default=None,
                   help=f"growth-rate tolerance, a fraction of the sub-critical damping (default {DEFAULT_STABILITY['tolerance']:g})")
    p.add_argument("--executor", choices=EXECUTORS, default=None, help="where units run (default: process)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="Dask scheduler (default: a local cluster)")
    p.add_argument("--no-report", action="store_true", help="do not write the reports at the end")
    p.add_argument("--dry-run", action="store_true", help="print the plan (units, stored ones, estimated time) and stop")
    p.add_argument("--force", action="store_true", help="recompute every unit, ignoring stored results")
    p.add_argument("--stored-only", action="store_true",
                   help="compute nothing: the sweep's manifest and reports from the units stored so far (the "
                        "last call after sweeps run in pieces; what is missing shows as missing)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help=SET_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    p.set_defaults(func=cmd_sweep)


def _stability_overrides(args) -> dict:
    out = {}
    if args.stability_periods is not None:
        out["periods"] = float(args.stability_periods)
    if args.stability_fraction is not None:
        out["fraction"] = float(args.stability_fraction)
    if args.stability_tolerance is not None:
        out["tolerance"] = float(args.stability_tolerance)
    return out


def cmd_sweep(args) -> int:
    case, solver_cls, solver_settings = setup_from_args(args)
    plan = make_plan(case, solver_cls.name, setting("schemes", args.schemes, "all"), args.n_per_period,
                     tables=args.tables, periods=args.periods, solver_settings=solver_settings,
                     stability=_stability_overrides(args), search_start=args.search_start, seed=args.seed,
                     search={k: v for k, v in (("xtol", args.xtol), ("step", args.first_step)) if v is not None})
    results = output_dir(setting("results", args.results, DEFAULT_RESULTS), "--results")
    reports = output_dir(setting("reports", args.reports, DEFAULT_REPORTS), "--reports")
    check_cache_dir()
    kind = setting("executor", args.executor, "dask" if args.scheduler else "process")
    store = ResultsStore(results)
    command = command_line(canonical_command("sweep", args))
    err = console(stderr=True)
    workers = int(args.workers or (1 if kind == "serial" else os.cpu_count() or 1))
    planned = plan_sweep(plan, store, force=args.force, workers=None if kind == "dask" and args.scheduler else workers)
    if args.dry_run:                         # no executor is started for a plan
        if args.json:
            print(json.dumps({"plan": {"needed": len(planned.needed), "later": len(planned.later), "stored": planned.stored,
                                       "estimated_seconds": planned.seconds, "workers": workers,
                                       "basis": planned.basis, "adaptive": planned.adaptive,
                                       "units": [unit_label(c) for c in planned.needed],
                                       "later_units": [unit_label(c) for c in planned.later]}}, default=float))
        else:
            print(planned.text(workers))
        return ExitCode.OK
    if args.stored_only and args.force:
        raise UsageError("--stored-only computes nothing: it cannot --force a recomputation")
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    where = (plan["case"]["name"], plan["solver"]["name"])
    piece = new_piece(started) if planned.needed and not args.stored_only else None
    before, executor, start = os.environ.get(PIECE_ENV), None, None
    try:
        if piece:                 # the records it stores, and its local workers', say which call stored them
            os.environ[PIECE_ENV] = piece
        executor = (make_executor("serial") if args.stored_only
                    else make_executor(kind, workers=args.workers, scheduler=args.scheduler))  # a bad scheduler: one line
        if not args.json:
            err.print(planned.text(workers) if not args.stored_only else
                      f"stored only: {planned.stored} units stored, {len(planned.needed) + len(planned.later)} missing "
                      "(not computed)",
                      highlight=False)
        if piece:                 # logged first, so that a call stopped part way still has an account
            close_stopped(store, *where)       # earlier calls killed part way: their accounts, frozen now
            start = piece_start(planned, command, workers, started, plan["solver"]["settings"], piece)
            log_piece(store, *where, start)
        outcome = run_sweep(plan, store, executor, force=args.force, progress=not args.json,
                            warn=lambda m: err.print(f"[yellow]warning:[/] {m}", highlight=False),
                            compute=not args.stored_only)
    except BaseException as exc:  # noqa: BLE001 - re-raised: the workers stop, the call's account is logged
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
        if start is not None:
            close_piece(store, *where, start, "interrupted" if isinstance(exc, KeyboardInterrupt) else
                        f"{type(exc).__name__}: {exc}")
        if isinstance(exc, KeyboardInterrupt):
            err.print("interrupted: what finished is stored; the same command resumes from it", highlight=False)
        raise
    finally:
        if before is None:
            os.environ.pop(PIECE_ENV, None)
        else:
            os.environ[PIECE_ENV] = before
    executor.shutdown()
    if piece:
        log_piece(store, *where, piece_account(planned, outcome, command, workers, started, piece))
    write_manifest(store, outcome, command)
    data = report.collect(outcome.analysis, store=store)
    files = [] if args.no_report else report.write_reports(data, reports, command=command)
    summary = (f"{outcome.reused} of {outcome.total} runs reused, {outcome.computed} computed, "
               f"{len(outcome.failures)} failed, in {outcome.wall_time_s:.1f} s on {outcome.executor}")
    if args.json:
        print(json.dumps({**report.as_json(data), "counts": {"total": outcome.total, "reused": outcome.reused,
                          "computed": outcome.computed, "failed": len(outcome.failures)},
                          "wall_time_s": outcome.wall_time_s, "reports": [str(f) for f in files],
                          "failures": [{"unit": unit_label(c), "error": e} for c, e in outcome.failures.values()]},
                         default=float))
    else:
        report.print_tables(data)
    err.print(summary, highlight=False)
    for cfg, e in outcome.failures.values():
        err.print(f"[red]failed:[/] {unit_label(cfg)}: {e}", highlight=False)
    if files and not args.json:
        err.print(f"reports: {files[0].parent}", highlight=False)
    return ExitCode.FAILED if outcome.failures else ExitCode.OK
