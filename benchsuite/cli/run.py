"""``benchsuite list``, ``run``, ``flutter`` and ``order``: the registry, one run, one flutter search, observed orders."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from benchsuite.cli.common import (SET_HELP, LazyProgress, add_common, check_cache_dir, console, output_dir, positive, print_summary,
                                   registry, scheme_and_n)
from benchsuite.errors import ExitCode, UsageError
from benchsuite.overrides import setup_from_args


def add_cli(sub) -> None:
    """Register ``list``, ``run``, ``flutter`` and ``order`` on the top-level parser's subparsers."""
    pl = sub.add_parser("list", help="list registered schemes, flow solvers and cases")
    pl.add_argument("kind", nargs="?", choices=["schemes", "solvers", "cases", "studies"],
                    help="what to list (default: schemes, solvers and cases)")
    pl.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    pl.set_defaults(func=cmd_list)

    pr = sub.add_parser("run", help="one coupled simulation")
    add_common(pr)
    pr.add_argument("--vstar", type=positive(float, "--vstar"),
                    help="speed index V* = U / (b omega_alpha sqrt(mu)) of the run (default: the case's)")
    pr.add_argument("--out", help="write the time history (CSV) and a plot (PNG) to this directory")
    pr.set_defaults(func=cmd_run)

    pf = sub.add_parser("flutter", help="flutter speed index by root-finding the growth rate in V*")
    add_common(pf)
    pf.add_argument("--vstar", type=positive(float, "--vstar"), help="starting guess (default: the solver's reference or the case's)")
    pf.add_argument("--xtol", type=positive(float, "--xtol"),
                    help="relative tolerance of the root (default 1e-8; a 3D search wants about 1e-3)")
    pf.add_argument("--first-step", type=positive(float, "--first-step"),
                    help="the first relative bracketing step (default 0.01)")
    pf.add_argument("--results", metavar="DIR",
                    help="keep each run of the search under DIR as it finishes, so that a stopped search "
                         "resumes from its runs (default: keep nothing)")
    pf.set_defaults(func=cmd_flutter)

    po = sub.add_parser("order", help="observed order of accuracy against a linear solver's exact solution")
    po.add_argument("--case", help="registered case name or case TOML (default: isogai-a)")
    po.add_argument("--solver", help="a linear flow solver with an exact solution (default: theodorsen)")
    po.add_argument("--schemes", default="all", help="all or a comma-separated list")
    po.add_argument("--n-list", default="50,100,200,400", help="N values of the fit")
    po.add_argument("--vstar-fraction", type=positive(float, "--vstar-fraction"), default=0.9,
                    help="V* as a fraction of the reference flutter speed")
    po.add_argument("--periods", type=positive(float, "--periods"), help="periods of each run (default 4)")
    po.add_argument("--set", action="append", metavar="KEY=VALUE", help=SET_HELP)
    po.add_argument("--json", action="store_true")
    po.set_defaults(func=cmd_order, solver_default="theodorsen")


def cmd_list(args) -> int:
    from rich.table import Table

    reg = registry()
    kinds = [args.kind] if args.kind else ["schemes", "solvers", "cases"]
    out: dict[str, list[dict]] = {}
    for kind in kinds:
        rows = []
        for name, obj in reg.items(kind).items():
            if kind == "schemes":
                rows.append({"name": name, "order": obj.order, "fluid_solves_per_step": obj.fluid_solves_per_step,
                             "history": obj.history, "description": obj.description})
            elif kind == "studies":
                rows.append({"name": name, "solver": obj.solver, "out": obj.out, "cost": obj.cost,
                             "description": obj.description})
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
    con = console()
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

    case, solver_cls, solver_settings = setup_from_args(args)
    reg = registry()
    scheme, n = scheme_and_n(args, case)
    vstar = args.vstar if args.vstar is not None else case.vstar
    periods = args.periods or case.periods
    out = None if not args.out else output_dir(args.out, "--out")   # checked before any computing
    check_cache_dir()
    bar = LazyProgress(f"{case.name}/{solver_cls.name}/{scheme} N={n} V*={vstar:g}", enabled=not args.json)
    t0 = time.perf_counter()
    try:
        flow = make_solver(case, solver_cls.name, solver_settings, reg)
        resp = simulate(case, flow, scheme, vstar=vstar, n_per_period=n, periods=periods, registry=reg, on_step=bar.step)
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
    if out is not None:
        try:
            summary["outputs"] = _write_outputs(resp, out)
        except OSError as exc:                 # never lose a finished run: write it elsewhere and say where
            import tempfile

            fallback = Path(tempfile.mkdtemp(prefix="benchsuite-run-"))
            summary["outputs"] = _write_outputs(resp, fallback)
            console(stderr=True).print(f"warning: --out {out}: {exc.strerror or exc}; the run's files are in {fallback}",
                                       highlight=False)
    if args.json:
        print(json.dumps(summary, default=float))
    else:
        print_summary("run", summary)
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
        name = resp.dof_names[i] if resp.dof_names else f"q{i + 1}"
        ax.set_ylabel(f"{name} ({'rad' if name in ('alpha', 'pitch', 'theta') else '–'})")
        ax.grid(alpha=0.3)
    axes_last = axes[-1] if resp.q.shape[1] > 1 else axes
    axes_last.set_xlabel("t / T_flutter (flutter periods)")
    fig.suptitle(f"{resp.case} · {resp.solver} · {resp.scheme} · N = {resp.n_per_period} · V* = {resp.vstar:.4g} ({resp.status})")
    fig.tight_layout()
    png = out / f"{stem}.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [str(csv), str(png)]


def cmd_flutter(args) -> int:
    from benchsuite.flutter import find_flutter
    from benchsuite.simulate import make_solver

    case, solver_cls, solver_settings = setup_from_args(args)
    reg = registry()
    scheme, n = scheme_and_n(args, case)
    check_cache_dir()
    flow = make_solver(case, solver_cls.name, solver_settings, reg)
    con = console(stderr=True)
    quiet = args.json

    def on_run(r):
        if not quiet:
            con.print(f"  V* = {r.vstar:.6f}  growth = {r.growth_rate:+.3e}  omega = {r.frequency:.4f}  ({r.status}, {r.wall_time_s:.2f} s)")

    search = {k: v for k, v in (("xtol", args.xtol), ("step", args.first_step)) if v is not None}
    periods = float(case.periods if args.periods is None else args.periods)
    cache = run_store(args.results, case, flow, scheme, n, periods) if args.results else None
    res = find_flutter(case, flow, scheme, n, periods=periods, vstar_guess=args.vstar, registry=reg, on_run=on_run,
                       run_cache=cache, **search)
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
            # the root is known to the search's tolerance: an error below it is reported as such, never
            # as a zero (or any digits) the search did not resolve
            from benchsuite.flutter import DEFAULT_SEARCH

            e, tol = res.flutter_speed_index / vref - 1.0, search.get("xtol", DEFAULT_SEARCH["xtol"])
            out["relative_error"] = e
            out["relative_error_resolution"] = tol
            out["relative_error_text"] = f"< {tol:g}" if abs(e) < tol else f"{e:+.3e}"
    out.update(published_comparison(case, res.flutter_speed_index, res.flutter_frequency))
    if args.json:
        print(json.dumps(out, default=float))
    else:
        print_summary("flutter", out)
    return ExitCode.OK if res.status == "ok" else ExitCode.FAILED


def run_store(root: str, case, flow, scheme: str, n: int, periods: float):
    """A flutter search's run cache under ``root`` (:func:`benchsuite.store.stored_runs`, one
    ``flutter-run`` record a run under ``root/flutter-run/``) keyed by the case, the flow solver and its
    settings, the scheme, N and the run length (what a run depends on; the search's tolerance and start
    choose which runs, so they are not in a key) and the run's V*."""
    from benchsuite.api import stored_settings
    from benchsuite.store import stored_runs
    from benchsuite.sweep.plan import case_config
    from benchsuite.validate import UnitStore

    return stored_runs(UnitStore(Path(root)), {
        "case": case_config(case, flow.name), "solver": flow.name,
        "settings": stored_settings(type(flow).settings_spec, flow.settings), "scheme": scheme,
        "n_per_period": int(n), "periods": float(periods)})


def published_comparison(case, vstar: float | None, frequency: float | None) -> dict:
    """The case's published flutter point at its Mach number and mass ratio (``[published]``, e.g. an
    experiment's) and the search's differences from it; ``{}`` where the case publishes none there."""
    mu = case.structure.get("mu")
    for p in case.published.get("flutter_points", []) if case.published else []:
        if abs(p["mach"] - case.mach) < 5e-4 and (mu is None or abs(p["mu"] / mu - 1.0) < 1e-3):
            out = {"published_flutter_speed_index": p["flutter_speed_index"],
                   "published_frequency_ratio": p["frequency_ratio"],
                   "published_source": p.get("source") or case.published.get("source", "")}
            if vstar is not None:
                out["published_difference"] = vstar / p["flutter_speed_index"] - 1.0
            if frequency is not None:
                out["published_frequency_difference"] = frequency / p["frequency_ratio"] - 1.0
            return out
    return {}


# -- order ------------------------------------------------------------------------------------------
def cmd_order(args) -> int:
    from rich.table import Table

    from benchsuite.verification import observed_order

    case, solver_cls, solver_settings = setup_from_args(args)
    reg = registry()
    names = reg.names("schemes") if args.schemes in (None, "all") else [s.strip() for s in args.schemes.split(",")]
    for n in names:
        reg.scheme(n)
    ns = _int_list(args.n_list, "--n-list")
    rows = []
    bar = LazyProgress("observed orders", enabled=not args.json)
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
    console().print(t)
    return ExitCode.OK


def _int_list(text: str, flag: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{flag}: expected comma-separated integers, got {text!r}") from None
    if len(vals) < 2 or min(vals) < 1:
        raise UsageError(f"{flag}: need at least two positive integers, got {text!r}")
    return vals
