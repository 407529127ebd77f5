r"""N sweeps: how many steps per flutter period each coupling scheme needs, how fast it converges, what it costs.

A sweep is a *plan* (case, flow solver and its settings, schemes, the list of N, periods, the
search and stability parameters; see :func:`make_plan`) turned into independent *units*, each one
stored as it finishes (:mod:`benchsuite.store`):

``flutter`` unit (one per scheme and N)
    A flutter search (:func:`flutter_search`): the root in ``V*`` of the identified growth rate of
    runs of ``periods`` flutter periods, from ``V0`` (the flow solver's linear reference where it
    has one, else the case's ``vstar``).  Its runs give the convergence table, their timings the
    cost table, and the first one (at ``V0``, the same speed for every N) the response figures.
``stability`` unit (one per scheme, N and V*)
    One short run (``stability_periods``) at a sub-critical speed ``V1 = fraction * V_ref`` or at
    the flutter point ``V2 = V_ref``.

The stability limit of a scheme is found by scanning N up a geometric grid and bisecting
(:class:`StabilityScan`); the N at which a run is needed depends on earlier verdicts, so the
:class:`Planner` works out, from what is known so far, which units are needed next.  The same
planner, fed from the store only, is what :mod:`benchsuite.report` replays: a report never
recomputes.

Stability criterion (:func:`verdict`), at both ``V1`` and ``V2``: the run stays bounded (no
divergence: ``max |E|`` below ``1e4`` times its initial value over ``stability_periods``), and the
growth rate identified from it (matrix pencil, fastest-growing significant oscillatory mode) agrees
with the converged one within a band,

.. math::
    \sigma_c - \tau_d s \le \sigma \le \sigma_c + \tau_g s, \qquad s = |\sigma_c(V_1)|,

``tau_g = tolerance = 0.5`` on the growing side and ``tau_d = damping_tolerance = 1.0`` on the damped
side: growth beyond the converged response is what instability is, while extra numerical damping is
an error of accuracy, tolerated up to twice the converged damping.  ``sigma_c`` is exact where the
flow solver gives its coupled linear system (:meth:`~benchsuite.api.FlowSolver.monolithic_matrix`:
the least-damped oscillatory eigenvalue), else the median over the plan's schemes of the growth
rates of their runs at the finest N that stay bounded and turn near the flutter frequency
(``PARASITIC_BAND``): one reference for all, so that a scheme unstable at every N (explicit Adams
with the flow's own added mass, for one) is not measured against itself.  At the flutter point the
growing-side band is a flutter speed some per cent or less below ``V_ref`` (the report works out how much from the slope ``d sigma / d V*`` there).

The package, one job a module: :mod:`~benchsuite.sweep.plan` (the plan and the units' configurations),
:mod:`~benchsuite.sweep.units` (one unit, computed in a worker), :mod:`~benchsuite.sweep.stability`
(the criterion and the scan in N), :mod:`~benchsuite.sweep.planner` (which units are needed, and what
the known ones say), :mod:`~benchsuite.sweep.execution` (the scheduling loop, the manifest).  The
flutter search itself is :mod:`benchsuite.flutter`'s, re-exported here.
"""

from __future__ import annotations

from benchsuite.flutter import (DEFAULT_SEARCH, PARASITIC_BAND, PARASITIC_XTOL, flutter_search, growing_run,
                                in_band, root_status, run_summary)
from benchsuite.sweep.execution import SweepOutcome, run_sweep, write_manifest
from benchsuite.sweep.plan import (DEFAULT_STABILITY, HISTORY_SAMPLES_PER_PERIOD, PAPER_N, TABLES, case_config,
                                   case_from_config, flutter_config, make_plan, parse_n_list, parse_schemes,
                                   parse_tables, stability_config)
from benchsuite.sweep.planner import Analysis, Planner, SchemeStability, finest_roots, kept_searches
from benchsuite.sweep.stability import FAILED, StabilityScan, is_failed, least_damped_oscillatory, verdict
from benchsuite.sweep.units import execute_unit, outcome_text, unit_label

__all__ = [
    "DEFAULT_SEARCH", "PARASITIC_BAND", "PARASITIC_XTOL", "flutter_search", "growing_run", "in_band", "root_status",
    "run_summary",
    "SweepOutcome", "run_sweep", "write_manifest",
    "DEFAULT_STABILITY", "HISTORY_SAMPLES_PER_PERIOD", "PAPER_N", "TABLES", "case_config", "case_from_config",
    "flutter_config", "make_plan", "parse_n_list", "parse_schemes", "parse_tables", "stability_config",
    "Analysis", "Planner", "SchemeStability", "finest_roots", "kept_searches",
    "FAILED", "StabilityScan", "is_failed", "least_damped_oscillatory", "verdict",
    "execute_unit", "outcome_text", "unit_label",
]
