"""The report on the terminal (rich tables on stdout) and as one JSON object for machines."""

from __future__ import annotations

from benchsuite.report.data import SweepData
from benchsuite.report.rows import REPORT_PERIODS
from benchsuite.report.estimates import order_text
from benchsuite.report.tables import (all_tables, convergence_cell, error_cell, fmt, limit_text, published_limits,
                                      stability_cell, wide)


def print_tables(data: SweepData, console=None) -> None:
    from rich.console import Console
    from rich.table import Table

    con = console or Console(soft_wrap=True)
    if console is None and not con.is_terminal:
        con = Console(soft_wrap=True, width=200)           # files and pipes: no truncated cells
    plan = data.plan
    t = all_tables(data)
    schemes, ns = plan["schemes"], plan["n_per_period"]
    title = f"{plan['case']['name']} · {plan['solver']['name']}"
    if "convergence" in plan["tables"]:
        tab = Table(title=f"{title}: flutter speed index V*_f (reference {fmt(data.analysis.reference.get('vstar'), '.6g')})")
        for col in ["scheme"] + [f"N={n}" for n in ns]:
            tab.add_column(col, justify="right")
        for row in wide(t["convergence"], schemes, ns, convergence_cell):
            tab.add_row(*row)
        con.print(tab)
        tab = Table(title=f"{title}: relative error of V*_f")
        for col in ["scheme"] + [f"N={n}" for n in ns] + ["order"]:
            tab.add_column(col, justify="right")
        for row in wide(t["convergence"], schemes, ns, error_cell):
            tab.add_row(*row, order_text(t["orders"].get(row[0]), t["orders_asymptotic"].get(row[0])))
        con.print(tab)
    if "stability" in plan["tables"]:
        tab = Table(title=f"{title}: stability limit (bounded at the sub-critical V*) and accuracy limit")
        pub, pub_cols, _ = published_limits(plan)
        for col in ("scheme", "stability limit", "accuracy limit", "just below", "why it fails accuracy just below",
                    *pub_cols):
            tab.add_column(col)
        for r in t["stability"]:
            tab.add_row(r["scheme"], stability_cell(r), limit_text(r), fmt(r["n_below"], "d"), r["failure_below"] or "—",
                        *([pub.get(r["scheme"], "—")] if pub_cols else []))
        con.print(tab)
    if "cost" in plan["tables"]:
        tab = Table(title=f"{title}: wall time of {REPORT_PERIODS:g} flutter periods (s)")
        for col in ["scheme", "solves/step"] + [f"N={n}" for n in ns]:
            tab.add_column(col, justify="right")
        by = {(r["scheme"], r["n_per_period"]): r for r in t["cost"]}
        for s in schemes:
            fs = next((by[(s, n)]["fluid_solves_per_step"] for n in ns if (s, n) in by
                       and by[(s, n)]["fluid_solves_per_step"] is not None), None)
            tab.add_row(s, fmt(fs, ""), *[fmt(by[(s, n)]["wall_time_20_periods_s"], ".3g") if (s, n) in by else ""
                                          for n in ns])
        con.print(tab)
    if data.missing or data.corrupt:
        con.print(f"incomplete: {len(data.missing)} units missing, {len(data.corrupt)} corrupt")


def as_json(data: SweepData) -> dict:
    t = all_tables(data)
    from benchsuite.store import json_safe

    return json_safe({"case": data.plan["case"]["name"], "solver": data.plan["solver"]["name"],
                      "schemes": data.plan["schemes"], "n_per_period": data.plan["n_per_period"],
                      "reference": data.analysis.reference, "tables": {k: t[k] for k in data.plan["tables"]},
                      "observed_orders": t["orders"], "observed_orders_asymptotic": t["orders_asymptotic"],
                      "difference_orders": {k: {"order": p, "extrapolated": v} for k, (p, v) in t["difference_orders"].items()},
                      "missing": data.missing, "corrupt": data.corrupt})
