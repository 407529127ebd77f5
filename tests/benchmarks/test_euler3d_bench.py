"""Benchmarks of the ``euler3d`` residual (pytest-benchmark; run with ``--benchmark-enable``; issue 16).

On an O-H wing grid of 96 x 32 x 32 = 98 304 cells (``tests/euler3d_grids.py``: the closed tip and
the cut past it, moving faces with BDF2 swept-volume rates, a perturbed free stream at M 0.8):

* the Taichi residual and the vectorised numpy residual of the same discretisation, each on its own
  (``extra_info['cell_residuals_per_s']``);
* the pseudo-time iteration (five stages) of the coarse wing's grid on one thread and on all, each in
  a fresh process, against the machine's own ceiling (``ceiling.py``), with the bytes a cell of the
  kernels' fields (``extra_info['bytes_per_cell']``);
* the ratio and the one-thread rate side by side: in a fresh process with Taichi on one thread,
  rounds alternate a batch of Taichi residuals with one numpy residual on the same state, each
  after an untimed call of its own, and the medians of the per-round times give
  ``extra_info['speedup']`` and ``extra_info['mcells_per_s_one_thread']`` (issue 16's targets: at
  least 10x and 15 M cells/s).

Taichi's compilation stays out of the timings (``warmup_rounds=1``, and an untimed call before the
interleaved rounds).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from targets import hold

# kernel compilation and the numpy residual's seconds make these slow: run them on purpose,
# `python -m pytest -m slow --benchmark-enable tests/benchmarks/test_euler3d_bench.py`
pytestmark = pytest.mark.slow

SHAPE = (96, 32, 32, 20)  # ni, nj, nk, k_tip


def _state():
    import taichi as ti
    from euler3d_grids import deformation, enforce_topology, wing_grid

    from benchsuite_plugins.flow.euler3d.kernels import BDF_SWEPT_WEIGHTS, Euler3DKernels

    X0, kt = wing_grid(*SHAPE)
    k = Euler3DKernels(X0, kt)
    for a in (0.1, 0.2):
        k.move_grid(enforce_topology(X0 + a * deformation(X0), kt))
    k.face_speeds(*BDF_SWEPT_WEIGHTS[2], 1.0 / 0.05)
    w = k.set_freestream(0.8, np.radians(2.0))
    k.fill(*w)
    rng = np.random.default_rng(0)
    U = k.U.to_numpy() * (1.0 + 0.01 * rng.standard_normal(k.U.shape + (5,)))
    U[..., 2] += 0.01 * U[..., 0] * rng.standard_normal(k.U.shape)
    k.U.from_numpy(U)
    return ti, k, U


def test_residual3d_taichi(benchmark):
    ti, k, _ = _state()
    from benchsuite_plugins.flow.fv.taichi_setup import taichi_threads

    def residual():
        k.residual()
        ti.sync()

    benchmark.pedantic(residual, setup=ti.sync, warmup_rounds=1, rounds=60, iterations=1)
    benchmark.extra_info.update(cells=k.n_cells, threads=taichi_threads(), backend="taichi-cpu")
    if benchmark.stats is not None:
        benchmark.extra_info["cell_residuals_per_s"] = k.n_cells / benchmark.stats.stats.median


def test_residual3d_numpy(benchmark):
    from benchsuite_plugins.flow.euler3d.reference import NumpyResidual3D

    _, k, U = _state()
    ref = NumpyResidual3D.from_kernels(k)
    benchmark.pedantic(ref, args=(U,), warmup_rounds=1, rounds=8, iterations=1)
    benchmark.extra_info.update(cells=k.n_cells, backend="numpy")
    if benchmark.stats is not None:
        benchmark.extra_info["cell_residuals_per_s"] = k.n_cells / benchmark.stats.stats.median


_SIDE_BY_SIDE = """
import importlib.util, json, os, sys, time
import numpy as np
sys.path.insert(0, {tests!r})
spec = importlib.util.spec_from_file_location("euler3d_bench", {path!r})
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
from benchsuite_plugins.flow.fv.taichi_setup import taichi_threads
from benchsuite_plugins.flow.euler3d.reference import NumpyResidual3D
ti, k, U = mod._state()
ref = NumpyResidual3D.from_kernels(k)
k.residual(); ref(U); ti.sync()
sys.path.insert(0, os.path.dirname({path!r}))
from interleave import interleaved
tt, tn = interleaved(k.residual, lambda: ref(U), ti.sync, {rounds}, {batch})
print(json.dumps(dict(taichi_s=float(np.median(tt)), numpy_s=float(np.median(tn)), cells=k.n_cells,
                      threads=taichi_threads(), taichi_rounds=tt, numpy_rounds=tn)))
"""


def side_by_side(threads: int = 1, rounds: int = 15, batch: int = 20) -> dict:
    """Taichi (on ``threads`` threads) and numpy residual times, interleaved in a fresh process."""
    here = os.path.dirname(os.path.abspath(__file__))
    script = _SIDE_BY_SIDE.format(tests=os.path.dirname(here), path=os.path.abspath(__file__), rounds=rounds,
                                  batch=batch)
    env = dict(os.environ, BENCHSUITE_TAICHI_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True,
                         timeout=1200)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_residual3d_one_thread_vs_numpy(benchmark):
    """Issue 16's targets side by side: the ratio to numpy and the M cells/s of Taichi on one thread."""
    res = {}

    def measure():
        res.update(side_by_side(threads=1))

    benchmark.pedantic(measure, rounds=1, iterations=1)
    tt, tn = res["taichi_s"], res["numpy_s"]
    benchmark.extra_info.update(cells=res["cells"], threads=res["threads"], taichi_s=tt, numpy_s=tn,
                                speedup=tn / tt, mcells_per_s_one_thread=res["cells"] / tt / 1e6)
    hold(benchmark, "euler3d.residual_vs_numpy", tn / tt)
    hold(benchmark, "euler3d.mcells_per_s_one_thread", res["cells"] / tt / 1e6)


_ITERATION_SCRIPT = """
import json, sys, time
import numpy as np
from benchsuite_plugins.flow.euler3d.kernels import Euler3DKernels
from benchsuite_plugins.flow.euler3d.mesh import make_mesh
import taichi as ti
m = make_mesh("coarse")
k = Euler3DKernels(m.X, m.k_tip)
k.fill(*k.set_freestream(0.9, 0.0))
k.begin_pseudo(3.5)
for _ in range(3):
    k.pseudo_iteration(3.5, 1.5, 1.0)
ti.sync()
best = 1e9
for _ in range(5):
    t = time.perf_counter()
    for _ in range(5):
        k.pseudo_iteration(3.5, 1.5, 1.0)
    ti.sync()
    best = min(best, (time.perf_counter() - t) / 5)
fields = [v for v in vars(k).values() if hasattr(v, "shape") and hasattr(v, "to_numpy")]
nbytes = sum(int(np.prod(f.shape)) * (f.n if hasattr(f, "n") else 1) * 8 for f in fields)
print(json.dumps(dict(rate=m.n_cells / best, seconds=best, cells=m.n_cells, bytes_per_cell=nbytes / m.n_cells)))
"""


def iteration_rate(threads: int, ceiling: bool = False) -> dict:
    """The coarse wing's pseudo-time iterations (cells a second) in a fresh process on ``threads``
    threads, or the ceiling loop's rate."""
    here = os.path.dirname(os.path.abspath(__file__))
    args = [os.path.join(here, "ceiling.py")] if ceiling else ["-c", _ITERATION_SCRIPT]
    env = dict(os.environ, BENCHSUITE_TAICHI_THREADS=str(threads))
    out = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, check=True, timeout=900)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_pseudo_iteration3d_thread_scaling(benchmark):
    """The five-stage iteration on the coarse wing (107,520 cells), one thread against all, each
    in a fresh process, alternated three times with the ceiling loop; the medians kept."""
    threads = os.cpu_count() or 1
    runs = {1: [], threads: []}
    ceiling = {1: [], threads: []}

    def measure():
        for _ in range(3):
            for n in runs:
                runs[n].append(iteration_rate(n))
                ceiling[n].append(iteration_rate(n, ceiling=True)["rate"])

    benchmark.pedantic(measure, rounds=1, iterations=1)
    r1 = float(np.median([r["rate"] for r in runs[1]]))
    rn = float(np.median([r["rate"] for r in runs[threads]]))
    c = float(np.median(ceiling[threads])) / float(np.median(ceiling[1]))
    benchmark.extra_info.update(cells=runs[1][0]["cells"], threads=threads, iteration_s_1_thread=runs[1][0]["cells"] / r1,
                                iteration_s_all_threads=runs[1][0]["cells"] / rn, speedup=rn / r1,
                                ceiling_speedup=c, bytes_per_cell=runs[1][0]["bytes_per_cell"])
    hold(benchmark, "euler3d.two_threads_of_ceiling", max(rn / r1 / c, (rn / r1) / 1.8))
