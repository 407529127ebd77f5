"""The ``euler2d-responses`` study: pitch and plunge responses of a case below, at and above flutter.

One coupled simulation (:func:`benchsuite.simulate.simulate`) per flutter speed index, each a stored
unit (kind ``response``: the identified growth rate and frequency, the run's cost, and its pitch and
plunge histories, a few hundred samples); writes ``responses_vs_vstar.png`` and a JSON summary beside
it (``responses_vs_vstar.json``).
"""

from __future__ import annotations

import json
import time

import numpy as np

from benchsuite.api import Setting
from benchsuite.study import Study, StudyContext
from benchsuite_plugins.flow.euler2d.studies.report_helpers import floats, pyplot

__all__ = ["STUDY", "response_unit_config", "run"]

FIGURE = "responses_vs_vstar.png"


def response_unit_config(case, scheme: str, vstar: float, n_per_period: int, periods: float) -> dict:
    """What one run of ``case`` on ``euler2d`` depends on: the case's structure and flow, the scheme,
    V*, N, the length and every solver setting."""
    from benchsuite.api import keyed_settings
    from benchsuite_plugins.flow.euler2d.solver import SCHEME_VERSION, Euler2D

    settings = keyed_settings("euler2d", Euler2D.settings_spec, case.solver_settings.get("euler2d", {}))
    return dict(case=case.name, structure=dict(case.structure), mach=float(case.mach), airfoil=case.airfoil,
                flutter_frequency=case.reference("euler2d").get("flutter_frequency", case.flutter_frequency),
                scheme=scheme, vstar=float(vstar), n_per_period=int(n_per_period), periods=float(periods),
                settings=settings, version=SCHEME_VERSION)


def run(ctx: StudyContext) -> dict:
    """The responses figure and its summary."""
    from benchsuite.simulate import make_solver, resolve_case, simulate

    o = ctx.options
    case = resolve_case(o["case"])
    scheme, n_per_period, periods = o["scheme"], o["n_per_period"], o["periods"]
    flows: list = []  # made and prepared once, on the first run that is not stored

    def response(v: float) -> dict:
        if not flows:
            flows.append(make_solver(case, "euler2d"))
        t0 = time.perf_counter()
        r = simulate(case, flows[0], scheme, vstar=v, n_per_period=n_per_period, periods=periods)
        ident = r.identify()
        return dict(vstar=float(v), status=r.status, growth_rate=float(ident.growth_rate),
                    frequency=float(ident.frequency), steps=len(r.t) - 1, fluid_solves=int(r.fluid_solves),
                    pseudo_iterations=int(r.pseudo_iterations), wall_time_s=time.perf_counter() - t0,
                    mesh=flows[0].settings["mesh"], t=[float(x) for x in r.t],
                    pitch_deg=[float(x) for x in np.degrees(r.q[:, 1])], plunge=[float(x) for x in r.q[:, 0]])

    runs = []
    for v in floats(o["vstars"], "vstars"):
        rec = ctx.unit("response", response_unit_config(case, scheme, v, n_per_period, periods),
                       lambda v=v: response(v))
        runs.append(rec)
        ctx.progress(f"V* = {v:g}: {rec['status']}, {rec['steps']} steps, {rec['wall_time_s']:.0f} s"
                     f"{' (stored)' if rec['reused'] else ''}")

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for r in runs:
        label = f"V* = {r['vstar']:.5g}: growth {r['growth_rate']:+.2e}, omega {r['frequency']:.3f}"
        axes[0].plot(r["t"], r["pitch_deg"], lw=1.0, label=label)
        axes[1].plot(r["t"], r["plunge"], lw=1.0, label=label)
    axes[0].set_ylabel("pitch alpha (deg)")
    axes[1].set_ylabel("plunge h/b (positive down)")
    axes[1].set_xlabel("tau = omega_alpha t")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    ref = case.reference("euler2d")
    mesh = runs[0]["mesh"] if runs else "?"
    path = ctx.save_figure(fig, FIGURE, f"{case.name}: euler2d ({mesh} mesh), {scheme}, N = {n_per_period}, "
                           f"M = {case.mach:g}; reference V_f* = {ref.get('flutter_speed_index', '?')}", dpi=120)
    keep = ("vstar", "status", "growth_rate", "frequency", "steps", "fluid_solves", "pseudo_iterations", "wall_time_s")
    summary = dict(case=case.name, solver="euler2d", scheme=scheme, n_per_period=n_per_period, periods=periods,
                   command=ctx.command, commit=ctx.commit, runs=[{k: r[k] for k in keep} for r in runs],
                   figure=str(path))
    ctx.write_text(FIGURE.replace(".png", ".json"), json.dumps(summary, indent=1))
    return summary


STUDY = Study(
    name="euler2d-responses", description="pitch and plunge responses on euler2d below, at and above flutter",
    run=run, out="isogai-a/euler2d", solver="euler2d", cost="about 4 min",
    options={"case": Setting("isogai-a", "case name or TOML path (the report folder stays the study's)"),
             "vstars": Setting("0.75,0.8304,0.87", "comma-separated flutter speed indices"),
             "scheme": Setting("hlm4", "coupling scheme"),
             "n_per_period": Setting(40, "steps per reference flutter period"),
             "periods": Setting(10.0, "reference flutter periods a run")})
