"""Benchmarks of the sweep machinery (run with ``--benchmark-enable``): a flutter search, a small sweep, reuse."""

import pytest

from benchsuite.executors import SerialExecutor, limit_blas_threads
from benchsuite.plugins import default_registry
from benchsuite.simulate import make_solver, resolve_case
from benchsuite.store import ResultsStore
from benchsuite.sweep import flutter_search, make_plan, run_sweep

CASE = "typical-section"


@pytest.mark.parametrize("scheme, n", [("hlm4", 200), ("ca-rk", 200)])
def test_bench_flutter_search(benchmark, scheme, n):
    limit_blas_threads(1)
    case = resolve_case(CASE)
    flow = make_solver(case, "theodorsen")
    vf, _ = flow.reference_flutter(case, case.mach)
    cls = default_registry().scheme(scheme)
    found, _ = benchmark.pedantic(flutter_search, args=(case, flow, cls, n, 20.0, vf), rounds=3, warmup_rounds=1)
    res = found.as_dict()
    benchmark.extra_info.update(case=CASE, scheme=scheme, n_per_period=n, runs=res["n_runs"])
    assert res["status"] == "ok"


def test_bench_small_sweep_and_reuse(benchmark, tmp_path):
    plan = make_plan(resolve_case(CASE), "theodorsen", ["hlm2", "ia-rk"], [40, 100], periods=10.0)
    counter = iter(range(10**6))

    def fresh():
        return (plan, ResultsStore(tmp_path / f"r{next(counter)}")), {"executor": SerialExecutor()}

    out = benchmark.pedantic(run_sweep, setup=fresh, rounds=2, warmup_rounds=1)
    benchmark.extra_info.update(case=CASE, schemes="hlm2,ia-rk", n_per_period="40,100", units=out.total)
    store = ResultsStore(tmp_path / "reuse")
    run_sweep(plan, store, SerialExecutor())
    again = run_sweep(plan, store, SerialExecutor())
    assert again.computed == 0
