"""Tables and figures of a sweep, from stored results only (nothing is recomputed).

``benchsuite report --case C --solver S`` reads the latest sweep's plan (``results/C/S/sweep.json``),
replays the sweep's :class:`~benchsuite.sweep.Planner` against the store, and writes under
``reports/C/S/``:

- ``report.md``: the header (command, date, git commit, machine), the criterion, the tables;
- ``convergence.csv``: flutter speed index and its error per scheme and N (the paper's Table 1), and, where
  the reference is a case file's, the error against the solver's own converged value;
- ``stability.csv`` and ``stability_runs.csv``: each scheme's stability limit, and every run of the scan;
- ``cost.csv``: wall time of 20 flutter periods, fluid solves a step, time per fluid solve (Table 2);
- ``responses.png`` (Figs. 3-6), ``unstable.png`` (Fig. 7), ``accuracy_cost.png``, ``convergence.png``.

The package, one job a module: :mod:`~benchsuite.report.data` (the sweep replayed from the store),
:mod:`~benchsuite.report.rows` (each table's rows), :mod:`~benchsuite.report.estimates` (converged
estimates, the own converged value and its uncertainty, observed orders), :mod:`~benchsuite.report.tables`
(the tables as a whole and their cells), :mod:`~benchsuite.report.markdown` (``report.md`` and the CSV
files), :mod:`~benchsuite.report.figures`, :mod:`~benchsuite.report.terminal` (rich tables, JSON).
"""

from __future__ import annotations

from benchsuite.convergence import difference_order
from benchsuite.report.data import SweepData, collect, load, ok_record, stability_limits
from benchsuite.report.estimates import (CERTAINTY_WINDOW, EXTRAPOLATION_ORDERS, converged_estimates, difference_orders,
                                         growth_slope, observed_orders, own_uncertainty, resolution, self_converged)
from benchsuite.report.figures import draw_figures
from benchsuite.report.markdown import criterion_text, write_reports
from benchsuite.report.rows import REPORT_PERIODS, cost_rows, raw_convergence_rows, stability_rows, stability_run_rows
from benchsuite.report.tables import (all_tables, convergence_cell, convergence_rows, error_cell, limit_text,
                                      markdown_table, published_limits)
from benchsuite.report.terminal import as_json, print_tables

__all__ = [
    "difference_order",
    "SweepData", "collect", "load", "ok_record", "stability_limits",
    "CERTAINTY_WINDOW", "EXTRAPOLATION_ORDERS", "converged_estimates", "difference_orders", "growth_slope",
    "observed_orders", "own_uncertainty", "resolution", "self_converged",
    "draw_figures", "criterion_text", "write_reports",
    "REPORT_PERIODS", "cost_rows", "raw_convergence_rows", "stability_rows", "stability_run_rows",
    "convergence_cell", "convergence_rows", "error_cell", "limit_text", "markdown_table", "published_limits", "all_tables",
    "as_json", "print_tables",
]
