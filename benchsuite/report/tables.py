"""The report's tables as a whole (convergence rows with the errors against the own converged value,
orders, stability, cost) and the cells they are printed with, in markdown and on the terminal."""

from __future__ import annotations

import math
from typing import Any

from benchsuite.report.data import SweepData
from benchsuite.report.estimates import (difference_orders, observed_orders, orders_asymptotic, own_uncertainty,
                                         resolution, self_converged)
from benchsuite.report.rows import cost_rows, raw_convergence_rows, stability_rows, stability_run_rows


def convergence_rows(data: SweepData) -> list[dict]:
    """One row per scheme and N: status, flutter speed index, frequency, error against the reference
    (and against this solver's own converged value, :func:`self_converged`, where there is one)."""
    return _rows_and_own(data)[0]


def _rows_and_own(data: SweepData) -> tuple[list[dict], tuple[float | None, list[str], str]]:
    """:func:`convergence_rows` and the :func:`self_converged` value they were measured against."""
    rows = raw_convergence_rows(data)
    converged = self_converged(data, rows)
    own = converged[0]
    if own:
        for row in rows:
            if row["flutter_speed_index"] is not None:
                row["error_vs_converged"] = row["flutter_speed_index"] / own - 1.0
    return rows, converged


def all_tables(data: SweepData) -> dict:
    """Every table of the report, computed once: convergence rows (with the own converged value and its
    uncertainty), observed and difference orders, stability limits and runs, cost."""
    conv, converged = _rows_and_own(data)
    xtol = data.plan["search"]["xtol"]
    return {"convergence": conv, "self_converged": converged, "own_uncertainty": own_uncertainty(data, conv, converged),
            "orders": observed_orders(conv, xtol),
            "orders_asymptotic": orders_asymptotic(conv, xtol, _declared_orders(data.plan["schemes"])),
            "difference_orders": difference_orders(conv, resolution(xtol)),
            "stability": stability_rows(data), "stability_runs": stability_run_rows(data), "cost": cost_rows(data)}


def _declared_orders(schemes: list[str]) -> dict[str, int]:
    """The orders the installed schemes declare (a scheme no longer installed has none)."""
    from benchsuite.plugins import default_registry

    reg, out = default_registry(), {}
    for s in schemes:
        try:
            out[s] = int(reg.scheme(s).order)
        except Exception:  # noqa: BLE001 - an uninstalled scheme's stored results still report
            continue
    return out


def fmt(x: Any, spec: str = ".4g") -> str:
    """``x`` formatted by ``spec``; ``—`` for ``None`` and non-finite values."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return format(x, spec)


def convergence_cell(row: dict) -> str:
    """A convergence row's V*_f (``†`` below the stability limit), else its status."""
    if row["status"] == "missing" and row.get("search_runs"):
        return f"missing ({row['search_runs']} run{'s' if row['search_runs'] != 1 else ''} stored)"
    if row["status"] != "ok":
        return row["status"]
    return f"{row['flutter_speed_index']:#.6g}" + ("†" if row["below_stability_limit"] else "")


def error_cell(row: dict, key: str = "relative_error") -> str:
    """A convergence row's error ``key`` as ``+1.2e-03``, else its status (``—`` where there is none)."""
    if row["status"] != "ok" or row.get(key) is None:
        return row["status"] if row["status"] != "ok" else "—"
    return f"{row[key]:+.1e}"


def published_limits(plan: dict) -> tuple[dict, list[str], list[str]]:
    """The case file's ``[published.stability_limits]``: ``(scheme -> text, extra column, note lines)``."""
    pub = plan.get("published") or {}
    limits = pub.get("stability_limits") or {}
    if not limits:
        return {}, [], []
    return (dict(limits), ["published"],
            [f"`published`: the smallest stable N as {pub.get('stability_source') or pub.get('source', 'the case file')} "
             f"states it (quoted from "
             f"the case file's `[published]` table; a different flow solver and mesh, so a comparison of trends, "
             f"not a check of digits).", ""])


def limit_text(row: dict, which: str = "accuracy") -> str:
    """A stability row's ``accuracy`` or ``stability`` limit: ``N``, ``≤ N`` (passing from the first N
    tried), ``> N_max``, or its status; ``*`` where a tested N under the limit passes too (passing is not
    monotone there: the limit is the N from which every tested N passes)."""
    status = row["status"] if which == "accuracy" else row["stability_status"]
    limit = row[f"{which}_limit"]
    below = row["n_below"] if which == "accuracy" else row["stability_n_below"]
    if status != "done":
        return status
    if limit is None:
        return f"> {row['n_max']}"
    mark = "*" if row[f"{which}_passing_below"] else ""
    return (f"≤ {limit}" if below is None else str(limit)) + mark


def stability_cell(row: dict) -> str:
    """The stability limit with, where the run just below it grows, the growing mode: its frequency
    (``π/Δt``: it turns every step), the coordinate carrying it and the structural mode nearest in
    frequency; while the scan is pending, the largest N found unstable so far."""
    text = limit_text(row, "stability")
    if row.get("stability_status") == "pending" and row.get("stability_failing_so_far") is not None:
        return f"{text} (unstable up to N = {row['stability_failing_so_far']} so far)"
    w = row.get("growing_frequency_below")
    if row.get("stability_status") == "done" and row.get("stability_n_below") is not None and w is not None and w == w:
        what = ["ω = π/Δt" if row.get("growing_nyquist_below") else f"ω = {w:.3g}"]
        if row.get("growing_coordinate_below") is not None:
            what.append(f"in {row['growing_coordinate_below']}")
        if row.get("growing_nearest_mode_below") is not None:
            what.append(f"nearest mode {row['growing_nearest_mode_below']}")
        text += f" (N = {row['stability_n_below']}: {', '.join(what)})"
    return text


def wide(rows: list[dict], schemes: list[str], ns: list[int], cell) -> list[list[str]]:
    """Rows per scheme and N as one line per scheme with a ``cell(row)`` per N (empty where there is no row)."""
    by = {(r["scheme"], r["n_per_period"]): r for r in rows}
    return [[s] + [cell(by[(s, n)]) if (s, n) in by else "" for n in ns] for s in schemes]


def markdown_table(header: list[str], body: list[list[str]]) -> str:
    """A GitHub markdown table (``|`` in cells escaped)."""
    def esc(x: Any) -> str:
        return str(x).replace("|", "\\|")

    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in body]
    return "\n".join(lines)
