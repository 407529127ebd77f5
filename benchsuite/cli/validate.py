"""``benchsuite validate``: list the validation studies that plugins register, or run one."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from benchsuite.cli.common import DEFAULT_REPORTS, check_cache_dir, output_dir, print_summary, registry
from benchsuite.config import setting
from benchsuite.errors import ExitCode, UsageError


def add_cli(sub) -> None:
    """Register ``validate`` on the top-level parser's subparsers."""
    pv = sub.add_parser("validate", help="list or run the validation studies that plugins register",
                        epilog=_study_listing(), formatter_class=argparse.RawDescriptionHelpFormatter)
    pv.add_argument("study", nargs="?", help="the study to run (none: list them)")
    pv.add_argument("--reports", help=f"reports root; the study writes below it in its own folder (default: {DEFAULT_REPORTS}/, "
                    "a working folder; name reports/ to rebuild a committed report from its committed units)")
    pv.add_argument("--set", action="append", metavar="KEY=VALUE", help="a study option (listed by --json)")
    pv.add_argument("--force", action="store_true", help="recompute the study's stored units")
    pv.add_argument("--json", action="store_true", help="print one JSON object")
    pv.set_defaults(func=cmd_validate)


def _study_listing() -> str:
    reg = registry()
    lines = ["studies:"]
    for name, st in reg.items("studies").items():
        cost = f" ({st.cost})" if st.cost else ""
        lines.append(f"  {name:<22} {st.description}{cost}")
    return "\n".join(lines) if len(lines) > 1 else "studies: (none registered)"


def cmd_validate(args) -> int:
    from benchsuite.validate import run_study

    reg = registry()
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
    reports = output_dir(setting("reports", args.reports, DEFAULT_REPORTS), "--reports")
    check_cache_dir()
    summary, ctx = run_study(study, reports, options, force=args.force, command=command, quiet=args.json)
    out = {"study": study.name, "reports": str(ctx.out), "units_reused": ctx.reused, "units_computed": ctx.computed,
           **summary}
    if args.json:
        print(json.dumps(out, default=float))
    else:
        print_summary(f"validate {study.name}", {k: v for k, v in out.items() if not isinstance(v, (list, dict))})
    return ExitCode.OK
