"""One unit of a sweep, computed in a worker: a flutter search or one stability run.

:func:`execute_unit` is what an executor runs; it never raises for a failing run, and hands back the
``benchsuite`` logger's warnings of the unit so that the sweep can say each once.  :func:`unit_label`
and :func:`outcome_text` name a unit and its result in a few words (progress lines, failures, reports).
"""

from __future__ import annotations

import dataclasses

import json
import logging
import math
import os
import sys
import threading
import time
import traceback

import numpy as np

from benchsuite.api import BenchsuiteError, Case, FlowSolver
from benchsuite.executors import limit_blas_threads
from benchsuite.flutter import flutter_search, root_status, run_summary
from benchsuite.sweep.plan import case_from_config


_SOLVERS: dict[str, FlowSolver] = {}


def _flow_for(config: dict, case: Case, registry) -> FlowSolver:
    from benchsuite.simulate import make_solver

    # one instance per thread: a flow solver holds the state of the run it is in (Dask workers may be threads)
    key = json.dumps([config["case"], config["solver"], id(registry) if registry is not None else None,
                      threading.get_ident()], sort_keys=True)
    flow = _SOLVERS.get(key)
    if flow is None:
        if len(_SOLVERS) > 8:
            _SOLVERS.clear()
        flow = make_solver(case, config["solver"]["name"], config["solver"]["settings"], registry)
        _SOLVERS[key] = flow
    return flow


def _history(resp, samples_per_period: int) -> dict[str, np.ndarray]:
    stride = max(1, math.ceil(resp.n_per_period / samples_per_period))
    idx = np.arange(0, len(resp.t), stride)
    if idx[-1] != len(resp.t) - 1:
        idx = np.append(idx, len(resp.t) - 1)
    return {"t": resp.t[idx], "q": resp.q[idx]}


def _scheme_info(cls) -> dict:
    return {"order": cls.order, "family": cls.family or "", "fluid_solves_per_step": cls.fluid_solves_per_step,
            "history": cls.history, "min_steps_per_period": cls.min_steps_per_period}


def execute_unit(config: dict, registry=None, runs: str | None = None, case_source: str | None = None,
                 notes: bool = False) -> dict:
    """Compute one unit; never raises for a failing run: returns ``{"failed": True, "error": ...}`` instead.

    Returns ``{"result": dict, "arrays": dict}`` for a unit that ran (a run that diverges is a result).
    With ``runs`` (a store's root on a disk this worker shares with the sweep), a flutter search keeps
    each run there as it finishes (kind ``flutter-run``: the unit's configuration and the run's ``vstar``,
    its summary and its history), so a search stopped part way resumes from its runs, and a stability
    run keeps its result in the cache until the sweep has stored it.  ``case_source``:
    the case file, where the registry has no case of that name (:func:`~benchsuite.sweep.plan.case_from_config`).
    ``notes``: a flutter search prints a line on stderr as each of its runs ends (a sweep writing to a
    log, where a unit of an hour would otherwise say nothing until its end).
    """
    limit_blas_threads(1)
    with _captured_warnings() as warnings:
        out = _execute_unit(config, registry, runs, case_source, notes)
    if warnings:
        out["warnings"] = warnings
    return out


class _ListHandler(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


class _captured_warnings:
    """Collect the ``benchsuite`` logger's warnings of one unit, to hand them back to the sweep (once each)."""

    def __enter__(self) -> list[str]:
        self.logger = logging.getLogger("benchsuite")
        self.handler = _ListHandler()
        self.propagate = self.logger.propagate
        self.logger.addHandler(self.handler)
        self.logger.propagate = False
        return self.handler.messages

    def __exit__(self, *exc) -> bool:
        self.logger.removeHandler(self.handler)
        self.logger.propagate = self.propagate
        return False


def _run_store(config: dict, runs: str):
    """``(run_cache, first)``: the search's run cache in the store at ``runs`` (each run with its time
    history) and a function giving the first run's ``(response-like, history)`` where the search did
    not run it itself (it was stored)."""
    from types import SimpleNamespace

    from benchsuite.store import ResultsStore, stored_runs

    store = ResultsStore(runs)
    samples = config["history_samples_per_period"]

    def first(v: float):
        rec = store.load({**config, "kind": "flutter-run", "vstar": float(v)})
        r = rec.result
        return SimpleNamespace(dof_names=r["dof_names"], dt=r["dt"], period=r["period"]), rec.arrays()

    return stored_runs(store, config, lambda resp: _history(resp, samples)), first


def _run_note(config: dict):
    """A search's ``on_run``: one line on stderr a finished run (:func:`execute_unit`'s ``notes``)."""
    label = unit_label(config)

    def note(run) -> None:
        print(f"{time.strftime('%H:%M:%S')}   {label}: run at V* = {run.vstar:.6g}: {run.status}, growth "
              f"{run.growth_rate:+.4g}, {run.wall_time_s:.0f} s", file=sys.stderr, flush=True)

    return note


def _execute_unit(config: dict, registry=None, runs: str | None = None, case_source: str | None = None,
                  notes: bool = False) -> dict:
    from benchsuite.plugins import default_registry
    from benchsuite.simulate import flutter_frequency

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        reg = registry or default_registry()
        scheme_cls = reg.scheme(config["scheme"])
        guess = config.get("vstar_guess", config.get("vstar", 1.0))
        case = case_from_config(config["case"], config["solver"]["name"], guess, registry=reg)
        if case.source is None and case_source:
            case = dataclasses.replace(case, source=case_source)
        flow = _flow_for(config, case, reg)
        q0, qd0 = np.asarray(config["q0"], float), np.asarray(config["qdot0"], float)
        arrays = None
        if config["kind"] == "flutter":
            s = config["search"]
            run_cache, stored_first = _run_store(config, runs) if runs is not None else (None, None)
            found, first = flutter_search(case, flow, scheme_cls, config["n_per_period"], config["periods"], guess,
                                        step=s["step"], grow=s["grow"], vmin_factor=s["vmin_factor"],
                                        vmax_factor=s["vmax_factor"], xtol=s["xtol"], max_iter=s["max_iter"],
                                        q0=q0, qdot0=qd0, divergence_factor=config["divergence_factor"],
                                        omega_ref=flutter_frequency(case, flow), registry=reg, run_cache=run_cache,
                                        on_run=_run_note(config) if notes else None)
            res, resp = found.as_dict(), first
            if resp is None:  # the first run came from the run store
                resp, arrays = stored_first(found.runs[0]["vstar"])
        elif config["kind"] == "stability":
            from benchsuite.simulate import simulate

            from benchsuite.resume import run_checkpoint

            c1 = time.process_time()
            checkpoint = run_checkpoint("stability", config)   # a killed run goes on from its save and, on
            checkpoint.hold = runs is not None                 # the sweep's disk, keeps its result till stored
            resp = simulate(case, flow, scheme_cls, vstar=config["vstar"], n_per_period=config["n_per_period"],
                            periods=config["periods"], q0=q0, qdot0=qd0, registry=reg,
                            divergence_factor=config["divergence_factor"], checkpoint=checkpoint)
            res = run_summary(resp, time.process_time() - c1 + getattr(resp, "extra", {}).get("earlier_cpu_s", 0.0))
        else:
            raise BenchsuiteError(f"unknown unit kind {config['kind']!r}")
        res.update(scheme_info=_scheme_info(scheme_cls), dof_names=list(resp.dof_names), dt=resp.dt,
                   period=resp.period, unit_wall_time_s=time.perf_counter() - t0 + (
                       getattr(resp, "extra", {}).get("earlier_wall_s", 0.0) if config["kind"] == "stability" else 0.0),
                   unit_cpu_time_s=time.process_time() - c0 + (
                       getattr(resp, "extra", {}).get("earlier_cpu_s", 0.0) if config["kind"] == "stability" else 0.0),
                   worker_pid=os.getpid())
        return {"result": res, "arrays": arrays if arrays is not None else _history(resp, config["history_samples_per_period"])}
    except Exception as exc:  # noqa: BLE001 - a run that raises is a recorded failure, not the sweep's end
        return {"failed": True, "error": f"{type(exc).__name__}: {exc}",
                "traceback": "".join(traceback.format_exception(exc, limit=-8))}


def unit_label(cfg: dict) -> str:
    """``stability hlm4 N=75 V*=0.7``: which unit a configuration is."""
    s = f"{cfg['kind']} {cfg['scheme']} N={cfg['n_per_period']}"
    if cfg["kind"] == "stability":
        s += f" V*={cfg['vstar']:.6g}"
    return s


def outcome_text(result: dict) -> str:
    """``ok V*_f = 0.8304 (5 runs, 312 s)``: a finished unit's result in a few words; a flutter
    search's with its verdict (:func:`~benchsuite.flutter.root_status`: a root of a parasitic mode
    is ``unstable``, with the mode's frequency)."""
    status = str(result.get("status", "?"))
    omega_ref = (result.get("parasitic_rule") or {}).get("omega_ref")
    if "runs" in result and omega_ref:
        status = root_status(result, omega_ref)
    text = status
    vf = result.get("flutter_speed_index")
    if vf is not None and status == "ok":
        text += f" V*_f = {vf:.6g}"
    elif vf is not None:
        w = result.get("growing_frequency")
        text += f": root V* = {vf:.6g} of a parasitic mode" + (
            f" (frequency {w:.4g}, {w / omega_ref:.2f}x the reference flutter frequency {omega_ref:.4g})" if w and omega_ref else "")
    elif result.get("growth_rate") is not None and math.isfinite(result["growth_rate"]):
        text += f" growth {result['growth_rate']:.4g}"
    runs = result.get("runs") or []
    wall = sum(r.get("wall_time_s", 0.0) for r in runs) if runs else result.get("wall_time_s")
    extra = [f"{len(runs)} runs"] if runs else []
    if wall:
        extra.append(f"{wall:.3g} s")
    return text + (f" ({', '.join(extra)})" if extra else "")
