"""The ``benchsuite`` command: argparse subcommands, rich output, exit codes (pytest, tox).

Progress goes to stderr, tables to stdout, ``--json`` prints one JSON object for machines.
Bad input is one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any, Callable

from benchsuite import __version__
from benchsuite.api import Case
from benchsuite.errors import BenchsuiteError, ExitCode, SettingsError, UsageError
from benchsuite.config import setting
from benchsuite.overrides import CASE_KEYS, apply_overrides, setup_from_args as _setup  # noqa: F401


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        raise UsageError(f"{self.prog}: {message}")


# -- shared helpers -------------------------------------------------------------------------------
def _console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, soft_wrap=True)


def _registry():
    from benchsuite.plugins import default_registry

    return default_registry()


def _scheme_and_n(args, case: Case) -> tuple[str, int]:
    """The scheme (flag > BENCHSUITE_SCHEME > default hlm4) and N (flag > the case's), checked."""
    scheme = args.scheme or setting("scheme", None, "hlm4")
    scheme_cls = _registry().scheme(scheme)
    n = args.n_per_period or case.n_per_period
    if n < scheme_cls.min_steps_per_period:
        raise UsageError(f"--n-per-period {n} is below scheme {scheme!r}'s minimum of {scheme_cls.min_steps_per_period}")
    return scheme, n


class _LazyProgress:
    """A rich progress bar on stderr that appears only for work longer than a second."""

    def __init__(self, description: str, enabled: bool = True):
        self.description, self.enabled = description, enabled
        self.t0 = time.perf_counter()
        self.progress = None
        self.task = None

    def __call__(self, done: float, total: float) -> None:
        if not self.enabled:
            return
        if self.progress is None:
            if time.perf_counter() - self.t0 < 1.0:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self.progress = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed:.0f}/{task.total:.0f}"),
                                     TimeElapsedColumn(), TimeRemainingColumn(), console=_console(stderr=True), transient=True)
            self.progress.start()
            self.task = self.progress.add_task(self.description, total=total)
        self.progress.update(self.task, completed=done, total=total)

    def close(self):
        if self.progress is not None:
            self.progress.stop()


def _positive(kind: Callable, name: str):
    def conv(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (v > 0) or (isinstance(v, float) and not math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name} must be positive, got {text!r}")
        return v

    return conv


def _add_common(p: argparse.ArgumentParser, scheme: bool = True) -> None:
    p.add_argument("--case", help="registered case name or path of a case TOML (default: isogai-a)")
    p.add_argument("--solver", help="flow solver (default: the case's)")
    if scheme:
        p.add_argument("--scheme", default=None, help="coupling scheme (default: hlm4)")
    p.add_argument("--n-per-period", type=_positive(int, "--n-per-period"), help="steps per flutter period N (default: the case's)")
    p.add_argument("--periods", type=_positive(float, "--periods"), help="flutter periods to simulate (default: the case's)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a case or solver setting (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")


# -- list -------------------------------------------------------------------------------------------
def cmd_list(args) -> int:
    from rich.table import Table

    reg = _registry()
    kinds = [args.kind] if args.kind else ["schemes", "solvers", "cases"]
    out: dict[str, list[dict]] = {}
    for kind in kinds:
        rows = []
        for name, obj in reg.items(kind).items():
            if kind == "schemes":
                rows.append({"name": name, "order": obj.order, "fluid_solves_per_step": obj.fluid_solves_per_step,
                             "history": obj.history, "description": obj.description})
            elif kind == "solvers":
                rows.append({"name": name, "settings": {k: s.default for k, s in obj.settings_spec.items()},
                             "description": obj.description})
            else:
                rows.append({"name": name, "default_solver": obj.default_solver, "mach": obj.mach,
                             "vstar": obj.vstar, "title": obj.title})
        out[kind] = rows
    if args.json:
        print(json.dumps(out, indent=2, default=str))
        return ExitCode.OK
    con = _console()
    for kind, rows in out.items():
        t = Table(title=kind)
        for col in rows[0] if rows else ["name"]:
            t.add_column(col)
        for r in rows:
            t.add_row(*(str("varies" if v is None and k == "fluid_solves_per_step" else v) for k, v in r.items()))
        con.print(t)
    return ExitCode.OK


# -- run --------------------------------------------------------------------------------------------
def cmd_run(args) -> int:
    from benchsuite.simulate import make_solver, simulate

    case, solver_cls, solver_settings = _setup(args)
    reg = _registry()
    scheme, n = _scheme_and_n(args, case)
    vstar = args.vstar if args.vstar is not None else case.vstar
    periods = args.periods or case.periods
    bar = _LazyProgress(f"{case.name}/{solver_cls.name}/{scheme} N={n} V*={vstar:g}", enabled=not args.json)
    t0 = time.perf_counter()
    try:
        flow = make_solver(case, solver_cls.name, solver_settings, reg)
        resp = simulate(case, flow, scheme, vstar=vstar, n_per_period=n, periods=periods, registry=reg, progress=bar)
    finally:
        bar.close()
    total = time.perf_counter() - t0
    import numpy as np

    try:
        ident = resp.identify() if len(resp.t) > 8 else None
    except (ValueError, np.linalg.LinAlgError):
        ident = None
    summary = resp.summary()
    summary.update(
        growth_rate=None if ident is None else ident.growth_rate,
        frequency=None if ident is None else ident.frequency,
        damping_ratio=None if ident is None else ident.damping_ratio,
        total_wall_time_s=total,
    )
    if args.out:
        summary["outputs"] = _write_outputs(resp, Path(args.out))
    if args.json:
        print(json.dumps(summary, default=float))
    else:
        _print_summary("run", summary)
    return ExitCode.OK


def _write_outputs(resp, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    stem = f"{resp.case}_{resp.solver}_{resp.scheme}_N{resp.n_per_period}_V{resp.vstar:.4g}"
    csv = out / f"{stem}.csv"
    resp.to_frame().to_csv(csv, index=False)
    fig, axes = plt.subplots(resp.q.shape[1], 1, sharex=True, figsize=(7, 2.2 * resp.q.shape[1]))
    for i, ax in enumerate(list(axes) if resp.q.shape[1] > 1 else [axes]):
        ax.plot(resp.t / resp.period, resp.q[:, i], lw=1)
        ax.set_ylabel(resp.dof_names[i] if resp.dof_names else f"q{i + 1}")
        ax.grid(alpha=0.3)
    axes_last = axes[-1] if resp.q.shape[1] > 1 else axes
    axes_last.set_xlabel("t / T_flutter")
    fig.suptitle(f"{resp.case} · {resp.solver} · {resp.scheme} · N = {resp.n_per_period} · V* = {resp.vstar:.4g} ({resp.status})")
    fig.tight_layout()
    png = out / f"{stem}.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [str(csv), str(png)]


def _print_summary(title: str, summary: dict) -> None:
    from rich.table import Table

    t = Table(title=title, show_header=True)
    t.add_column("quantity")
    t.add_column("value")
    for k, v in summary.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        t.add_row(k, str(v))
    _console().print(t)


# -- flutter ----------------------------------------------------------------------------------------
def cmd_flutter(args) -> int:
    from benchsuite.flutter import find_flutter
    from benchsuite.simulate import make_solver

    case, solver_cls, solver_settings = _setup(args)
    reg = _registry()
    scheme, n = _scheme_and_n(args, case)
    flow = make_solver(case, solver_cls.name, solver_settings, reg)
    con = _console(stderr=True)
    quiet = args.json

    def on_run(r):
        if not quiet:
            con.print(f"  V* = {r.vstar:.6f}  growth = {r.growth_rate:+.3e}  omega = {r.frequency:.4f}  ({r.status}, {r.wall_time_s:.2f} s)")

    res = find_flutter(case, flow, scheme, n, periods=args.periods, vstar_guess=args.vstar, registry=reg, on_run=on_run)
    out = {
        "case": case.name, "solver": flow.name, "scheme": scheme, "n_per_period": n,
        "flutter_speed_index": res.flutter_speed_index, "flutter_frequency": res.flutter_frequency,
        "runs": len(res.runs), "status": res.status, "fluid_solves": res.fluid_solves, "wall_time_s": res.wall_time_s,
    }
    if res.parasitic_root is not None:
        from benchsuite.flutter import PARASITIC_BAND

        out["parasitic_root"], out["parasitic_frequency"] = res.parasitic_root, res.parasitic_frequency
        out["note"] = (f"the growth rate changes sign at V* = {res.parasitic_root:.6g} with a mode turning at "
                       f"omega = {res.parasitic_frequency:.4g}, outside {PARASITIC_BAND[0]:g}-{PARASITIC_BAND[1]:g} x the "
                       "flutter frequency: a parasitic (numerical) mode, so the scheme is unstable at this N")
    from benchsuite.simulate import reference_flutter

    vref, wref, src = reference_flutter(case, flow)
    if vref is not None:
        out["reference_flutter_speed_index"], out["reference_flutter_frequency"] = vref, wref
        out["reference_source"] = src
        if res.flutter_speed_index is not None:
            out["relative_error"] = res.flutter_speed_index / vref - 1.0
    if args.json:
        print(json.dumps(out, default=float))
    else:
        _print_summary("flutter", out)
    return ExitCode.OK if res.status == "ok" else ExitCode.FAILED


# -- order ------------------------------------------------------------------------------------------
def cmd_order(args) -> int:
    from rich.table import Table

    from benchsuite.verification import observed_order

    case, solver_cls, solver_settings = _setup(args)
    reg = _registry()
    names = reg.names("schemes") if args.schemes in (None, "all") else [s.strip() for s in args.schemes.split(",")]
    for n in names:
        reg.scheme(n)
    ns = _int_list(args.n_list, "--n-list")
    rows = []
    bar = _LazyProgress("observed orders", enabled=not args.json)
    try:
        for i, name in enumerate(names):
            r = observed_order(name, ns, case=case, solver=solver_cls.name, settings=solver_settings,
                               vstar_fraction=args.vstar_fraction, periods=args.periods or 4.0, registry=reg)
            rows.append(dataclasses.asdict(r))
            bar(i + 1, len(names))
    finally:
        bar.close()
    if args.json:
        print(json.dumps({"case": case.name, "solver": solver_cls.name, "settings": solver_settings, "orders": rows}, default=float))
        return ExitCode.OK
    t = Table(caption="N=...: largest relative error of q over the run", title=f"observed order · {case.name} · {solver_cls.name} {solver_settings or ''} · V* = {args.vstar_fraction:g} V_f")
    for col in ["scheme", "declared", "observed", *[f"N={n}" for n in ns]]:
        t.add_column(col, justify="right")
    for r in rows:
        t.add_row(r["scheme"], str(r["declared_order"]), f"{r['observed_order']:.2f}", *[f"{e:.2e}" for e in r["errors"]])
    _console().print(t)
    return ExitCode.OK


def _int_list(text: str, flag: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{flag}: expected comma-separated integers, got {text!r}") from None
    if len(vals) < 2 or min(vals) < 1:
        raise UsageError(f"{flag}: need at least two positive integers, got {text!r}")
    return vals


# -- validate ---------------------------------------------------------------------------------------
def _study_listing() -> str:
    reg = _registry()
    lines = ["studies:"]
    for name, st in reg.items("studies").items():
        cost = f" ({st.cost})" if st.cost else ""
        lines.append(f"  {name:<22} {st.description}{cost}")
    return "\n".join(lines) if len(lines) > 1 else "studies: (none registered)"


def cmd_validate(args) -> int:
    from benchsuite.validate import run_study

    reg = _registry()
    if not args.study:
        rows = [{"name": n, "solver": st.solver, "out": st.out, "cost": st.cost, "description": st.description,
                 "options": {k: o.default for k, o in st.options.items()}} for n, st in reg.items("studies").items()]
        if args.json:
            print(json.dumps({"studies": rows}, indent=2, default=str))
        else:
            print(_study_listing())
        return ExitCode.OK
    study = reg.study(args.study)
    options: dict[str, Any] = {}
    for item in args.set or []:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE")
        key, value = (x.strip() for x in item.split("=", 1))
        options[key] = value
    import shlex

    words = sys.argv[1:] if Path(sys.argv[0]).name == "benchsuite" else ["validate", args.study]
    command = shlex.join(["benchsuite", *words])
    summary, ctx = run_study(study, args.reports, options, force=args.force, command=command, quiet=args.json)
    out = {"study": study.name, "reports": str(ctx.out), "units_reused": ctx.reused, "units_computed": ctx.computed,
           **summary}
    if args.json:
        print(json.dumps(out, default=float))
    else:
        _print_summary(f"validate {study.name}", {k: v for k, v in out.items() if not isinstance(v, (list, dict))})
    return ExitCode.OK


# -- entry point ------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="benchsuite", description="Benchmark loosely coupled CFD-based flutter schemes.")
    p.add_argument("--version", action="version", version=f"benchsuite {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    pl = sub.add_parser("list", help="list registered schemes, flow solvers and cases")
    pl.add_argument("kind", nargs="?", choices=["schemes", "solvers", "cases"])
    pl.add_argument("--json", action="store_true")
    pl.set_defaults(func=cmd_list)

    pr = sub.add_parser("run", help="one coupled simulation")
    _add_common(pr)
    pr.add_argument("--vstar", type=_positive(float, "--vstar"), help="flutter speed index (default: the case's)")
    pr.add_argument("--out", help="write the time history (CSV) and a plot (PNG) to this directory")
    pr.set_defaults(func=cmd_run)

    pf = sub.add_parser("flutter", help="flutter speed index by root-finding the growth rate in V*")
    _add_common(pf)
    pf.add_argument("--vstar", type=_positive(float, "--vstar"), help="starting guess (default: the solver's reference or the case's)")
    pf.set_defaults(func=cmd_flutter)

    po = sub.add_parser("order", help="observed order of accuracy against a linear solver's exact solution")
    po.add_argument("--case", help="registered case name or case TOML (default: typical-section)")
    po.add_argument("--solver", help="a linear flow solver (default: the case's)")
    po.add_argument("--schemes", default="all", help="all or a comma-separated list")
    po.add_argument("--n-list", default="50,100,200,400", help="N values of the fit")
    po.add_argument("--vstar-fraction", type=_positive(float, "--vstar-fraction"), default=0.9,
                    help="V* as a fraction of the reference flutter speed")
    po.add_argument("--periods", type=_positive(float, "--periods"), help="periods of each run (default 4)")
    po.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a case or solver setting")
    po.add_argument("--json", action="store_true")
    po.set_defaults(func=cmd_order, case_default="typical-section")

    pv = sub.add_parser("validate", help="list or run the validation studies that plugins register",
                        epilog=_study_listing(), formatter_class=argparse.RawDescriptionHelpFormatter)
    pv.add_argument("study", nargs="?", help="the study to run (none: list them)")
    pv.add_argument("--reports", help="reports root; the study writes below it in its own folder (default: reports)")
    pv.add_argument("--set", action="append", metavar="KEY=VALUE", help="a study option (listed by --json)")
    pv.add_argument("--force", action="store_true", help="recompute the study's stored units")
    pv.add_argument("--json", action="store_true", help="print one JSON object")
    pv.set_defaults(func=cmd_validate)

    for extra in _extra_commands():
        extra(sub)
    return p


def _extra_commands() -> list[Callable]:
    """Subcommands defined beside the modules they drive (sweep, report)."""
    out = []
    try:
        from benchsuite import sweep

        if hasattr(sweep, "add_cli"):
            out.append(sweep.add_cli)
    except ImportError:
        pass
    try:
        from benchsuite import report

        if hasattr(report, "add_cli"):
            out.append(report.add_cli)
    except ImportError:
        pass
    return out


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="benchsuite: %(message)s", stream=sys.stderr)
    err = _console(stderr=True)
    # OpenBLAS's threads cost 3-5x on the tiny matrices of the schemes and the identification
    # (measured on this 2-core machine); the CFD solvers thread their own kernels.
    from benchsuite.executors import limit_blas_threads

    limit_blas_threads(1)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
