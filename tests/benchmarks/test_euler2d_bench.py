"""Benchmarks of the ``euler2d`` flow solver (pytest-benchmark; run with ``--benchmark-enable``).

* the JST residual: Taichi kernels vs the vectorised numpy evaluation of the same residual on the same
  mesh (``extra_info['cell_residuals_per_s']``), and their ratio measured interleaved in one test
  (``extra_info['speedup']``);
* thread scaling of the Taichi residual on the coarse, medium and fine meshes: one vs all threads,
  each measured in a fresh process because Taichi's thread count is fixed at ``ti.init``
  (``extra_info['speedup']``), beside the machine's ceiling (``ceiling.py``) and what one parallel
  loop of next to no work costs a call, against the same loop serialised (``wake.py``:
  ``extra_info['loop_call_us_*']``, ``extra_info['serial_call_us']``);
* one physical (BDF2 dual-time, multigrid) step of the Isogai section at Mach 0.8 on the coarse and
  medium meshes, with the multigrid cycles it took (``extra_info['pseudo_iterations_per_step']``).

Taichi's compilation stays out of the timings (``warmup_rounds=1``).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from benchsuite.api import RunSetup
from benchsuite.structure import typical_section
from targets import hold

LEVELS = ["coarse", "medium"]  # physical steps (each needs its steady state)
RESIDUAL_LEVELS = ["coarse", "medium", "fine"]

# Steady start-up states and kernel compilation make these minutes long: run them on purpose,
# `python -m pytest -m slow --benchmark-enable tests/benchmarks`.
pytestmark = pytest.mark.slow


def _state(level):
    import taichi as ti

    from benchsuite_plugins.flow.euler2d.kernels import EulerKernels
    from benchsuite_plugins.flow.euler2d.mesh import make_mesh

    m = make_mesh("naca64a010", level)
    k = EulerKernels(m)
    k.set_freestream(0.8, 0.0)
    k.set_motion(0.01, 0.02, (0.0, -0.01), -0.5)
    k.fill(1.0, 1.0, 0.0, 1.0 / (1.4 * 0.64))
    rng = np.random.default_rng(0)
    U = k.U.to_numpy() * (1.0 + 0.01 * rng.standard_normal((m.ni, m.nj, 4)))
    k.U.from_numpy(U)
    return ti, m, k, U


@pytest.mark.parametrize("level", RESIDUAL_LEVELS)
def test_residual_taichi(benchmark, level):
    ti, m, k, _ = _state(level)

    def residual():
        k.residual()
        ti.sync()

    benchmark.pedantic(residual, warmup_rounds=1, rounds=50, iterations=5)
    from benchsuite_plugins.flow.euler2d import taichi_threads

    benchmark.extra_info.update(level=level, cells=m.n_cells, threads=taichi_threads(), backend="taichi-cpu")
    if benchmark.stats is not None:
        benchmark.extra_info["cell_residuals_per_s"] = m.n_cells / benchmark.stats.stats.median


@pytest.mark.parametrize("level", RESIDUAL_LEVELS)
def test_residual_numpy(benchmark, level):
    from benchsuite_plugins.flow.euler2d.reference import NumpyResidual

    _, m, k, U = _state(level)
    ref = NumpyResidual(k)
    benchmark.pedantic(ref, args=(U,), warmup_rounds=1, rounds=10, iterations=1)
    benchmark.extra_info.update(level=level, cells=m.n_cells, backend="numpy")
    if benchmark.stats is not None:
        benchmark.extra_info["cell_residuals_per_s"] = m.n_cells / benchmark.stats.stats.median


@pytest.mark.parametrize("level", RESIDUAL_LEVELS)
def test_residual_taichi_vs_numpy(benchmark, level):
    """The ratio itself, measured interleaved: rounds alternate a batch of Taichi residuals with one
    numpy residual on the same state, each side after an untimed call of its own (the other side's
    round leaves the caches, and Taichi's thread pool, cold; a solver calls either in a loop), so that
    both see the same machine (this VM's load changes from one second to the next, and the separate
    benchmarks above run minutes apart); the medians of the per-round times give
    ``extra_info['speedup']``.  Numpy's time depends on the process's history as well: run alone in a
    fresh process this test measured numpy's coarse residual at 4.5 ms, after the other benchmarks
    at 2.8-3.0 ms (its temporaries come from fresh pages until glibc's mmap threshold has grown), so
    the ratio is quoted from a run of all the residual benchmarks together."""
    from benchsuite_plugins.flow.euler2d.reference import NumpyResidual

    ti, m, k, U = _state(level)
    ref = NumpyResidual(k)
    k.residual()
    ref(U)
    ti.sync()
    times = {"taichi": [], "numpy": []}
    batch = max(3, int(2e5 // m.n_cells))  # about the same wall time per side and round

    def rounds():
        from interleave import interleaved

        times["taichi"], times["numpy"] = interleaved(k.residual, lambda: ref(U), ti.sync, 15, batch)

    benchmark.pedantic(rounds, rounds=1, iterations=1)
    tt, tn = float(np.median(times["taichi"])), float(np.median(times["numpy"]))
    benchmark.extra_info.update(level=level, cells=m.n_cells, taichi_s=tt, numpy_s=tn, speedup=tn / tt,
                                cell_residuals_per_s=m.n_cells / tt)
    hold(benchmark, "euler2d.residual_vs_numpy", tn / tt)


_RATE_SCRIPT = """
import importlib.util, json, os, sys, time
sys.path.insert(0, os.path.dirname({path!r}))
spec = importlib.util.spec_from_file_location("euler2d_bench", {path!r})
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
_state = mod._state
ti, m, k, U = _state({level!r})
for _ in range(5):
    k.residual()
ti.sync()
best = 1e9
for _ in range(7):
    t = time.perf_counter()
    for _ in range(20):
        k.residual()
    ti.sync()
    best = min(best, (time.perf_counter() - t) / 20)
print(json.dumps(dict(rate=m.n_cells / best)))
"""


def residual_rate(level: str, threads: int) -> float | tuple[float, float]:
    """Cell residuals per second of the Taichi residual in a fresh process with ``threads`` threads
    (``level = "ceiling"``: the iterations per second of a plain compute-bound Taichi loop, the
    machine's own thread-scaling ceiling; ``"wake"``: the microseconds of a call of a kernel whose one
    parallel loop has next to no work and of the same loop serialised: their difference is what each
    parallel loop costs beyond its work and the launch)."""
    env = dict(os.environ, BENCHSUITE_TAICHI_THREADS=str(threads))
    here = os.path.dirname(os.path.abspath(__file__))
    args = [os.path.join(here, f"{level}.py")] if level in ("ceiling", "wake") else \
        ["-c", _RATE_SCRIPT.format(path=os.path.abspath(__file__), level=level)]
    out = subprocess.run([sys.executable, *args], env=env,
                         capture_output=True, text=True, check=True, timeout=600)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    return (got["us"], got["serial_us"]) if level == "wake" else got["rate"]


@pytest.mark.parametrize("level", RESIDUAL_LEVELS)
def test_residual_thread_scaling(benchmark, level):
    """One thread against all, each in a fresh process, alternated three times (this machine is
    shared: the median of the three per-process rates is kept).  With one thread every loop runs on
    the calling thread; grids under ``SERIAL_CELLS`` (the coarse mesh) do so with any number, so
    their speed-up is 1 by design (module notes of ``kernels``)."""
    threads = os.cpu_count() or 1
    rates = {1: [], threads: []}
    ceiling = {1: [], threads: []}
    wake = {1: [], threads: []}

    def measure():
        for _ in range(3):
            for n in rates:
                rates[n].append(residual_rate(level, n))
                ceiling[n].append(residual_rate("ceiling", n))
                wake[n].append(residual_rate("wake", n))

    benchmark.pedantic(measure, rounds=1, iterations=1)
    r1, rn = float(np.median(rates[1])), float(np.median(rates[threads]))
    c = float(np.median(ceiling[threads])) / float(np.median(ceiling[1]))
    benchmark.extra_info.update(level=level, rate_1_thread=r1, threads=threads, rate_all_threads=rn,
                                speedup=rn / r1, rate_per_core=rn / threads, ceiling_speedup=c,
                                rates_1_thread=rates[1], rates_all_threads=rates[threads],
                                loop_call_us_1_thread=float(np.median([w[0] for w in wake[1]])),
                                loop_call_us_all_threads=float(np.median([w[0] for w in wake[threads]])),
                                serial_call_us=float(np.median([w[1] for w in wake[1] + wake[threads]])))
    if level != "coarse":  # the coarse mesh runs on the calling thread by design (SERIAL_CELLS)
        hold(benchmark, "euler2d.two_threads_of_ceiling", max(rn / r1 / c, (rn / r1) / 1.8))


@pytest.mark.parametrize("level", LEVELS)
def test_physical_step_isogai(benchmark, level):
    """One BDF2 step of the Isogai section (M 0.8, V* 0.81) with the case's dt: N = 40 steps per
    period of its euler2d reference flutter frequency (``cases/isogai-a.toml``), multigrid dual time
    to the default pseudo tolerance.  The section pitches at that frequency with 1 deg amplitude."""
    from benchsuite.simulate import resolve_case, time_step
    from benchsuite_plugins.flow.euler2d.solver import Euler2D

    case = resolve_case(os.path.join(os.path.dirname(__file__), "..", "..", "cases", "isogai-a.toml"))
    st = typical_section(-2.0, 1.8, 3.48, 1.0, 60.0)
    s = Euler2D(mesh=level)
    s.prepare(case, 0.8)
    N = 40
    dt = time_step(case, s, N)
    omega = 2 * math.pi / (N * dt)
    amp = math.radians(1.0)
    s.start(RunSetup(case=case, structure=st, vstar=0.81, dt=dt, q0=np.zeros(2), qdot0=np.array([0.0, amp * omega])))
    n = [0]

    def step():
        n[0] += 1
        tau = n[0] * dt
        s.advance(np.array([0.0, amp * math.sin(omega * tau)]), np.array([0.0, amp * omega * math.cos(omega * tau)]))

    for _ in range(4):  # past the start-up steps
        step()
    it0, s0 = s.counters.pseudo_iterations, s.counters.fluid_solves
    benchmark.pedantic(step, warmup_rounds=1, rounds=20, iterations=1)
    steps = s.counters.fluid_solves - s0
    benchmark.extra_info.update(level=level, cells=s.mesh.n_cells, case="isogai-a", N=N,
                                pseudo_iterations_per_step=(s.counters.pseudo_iterations - it0) / steps,
                                pseudo_tol=s.settings["pseudo_tol"], multigrid=s.settings["multigrid"],
                                pseudo_max_iter=s.settings["pseudo_max_iter"])


def test_step_cost_hlm4_against_ialm4(benchmark):
    """The paper's cost claim (Table 2) on real CFD: HLM4 advances the flow once a step, IALM4 (its
    predictor-corrector) twice, so an IALM4 step costs about twice an HLM4 step.  Isogai Case A on
    the coarse mesh at N = 40, V* = 0.729, the steps after the start-up, alternated scheme by scheme
    (medians of three rounds of 6 steps each)."""
    import time

    from benchsuite.simulate import build_scheme, make_solver, resolve_case, time_step
    from benchsuite.structure import structure_from_case

    case = resolve_case("isogai-a")
    flow = make_solver(case, "euler2d")
    st = structure_from_case(case)
    dt = time_step(case, flow, 40)
    per_step = {"hlm4": [], "ialm4": []}

    def measure():
        for _ in range(3):
            for name in per_step:
                sch, _ = build_scheme(_scheme(name), st, flow, 0.729, dt, np.zeros(2), np.array([0.0, 0.01]), case)
                for _ in range(6):          # the start-up block and its first steps
                    sch.step()
                t0 = time.perf_counter()
                for _ in range(6):
                    sch.step()
                per_step[name].append((time.perf_counter() - t0) / 6)

    benchmark.pedantic(measure, rounds=1, iterations=1)
    h, i = float(np.median(per_step["hlm4"])), float(np.median(per_step["ialm4"]))
    benchmark.extra_info.update(case="isogai-a", N=40, hlm4_step_s=h, ialm4_step_s=i, ratio=i / h)
    hold(benchmark, "euler2d.ialm4_step_over_hlm4_step", i / h)


def _scheme(name):
    from benchsuite.plugins import default_registry

    return default_registry().scheme(name)
