"""Executors: serial futures, process pool restart, Dask errors, single-threaded BLAS."""

import concurrent.futures as cf
import os
import time

import pytest

from benchsuite.api import BenchsuiteError
from benchsuite.executors import DaskExecutor, ProcessExecutor, SerialExecutor, limit_blas_threads, make_executor


def test_blas_limit_is_idempotent():
    """In a fresh process (the test session's conftest has already set the limit in this one): the
    first call sets the BLAS threads (to 1, as threadpoolctl then reports where it is installed),
    the second does nothing and says so."""
    import subprocess
    import sys

    script = ("import json\nfrom benchsuite.executors import limit_blas_threads\n"
              "first = limit_blas_threads(1)\nsecond = limit_blas_threads(1)\n"
              "try:\n    from threadpoolctl import threadpool_info\n"
              "    threads = [p['num_threads'] for p in threadpool_info() if p.get('user_api') == 'blas']\n"
              "except ImportError:\n    import ctypes\n    threads = []\n"
              "    libs = {ln.split()[-1] for ln in open('/proc/self/maps') if 'blas' in ln.lower() and ln.split()[-1].startswith('/')}\n"
              "    for path in libs:\n        lib = ctypes.CDLL(path)\n"
              "        for sym in ('openblas_get_num_threads', 'scipy_openblas_get_num_threads', 'scipy_openblas_get_num_threads64_'):\n"
              "            if hasattr(lib, sym):\n                threads.append(getattr(lib, sym)())\n"
              "print(json.dumps(dict(first=first, second=second, threads=threads)))")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                         env={**os.environ, "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"})
    d = __import__("json").loads(out.stdout.strip().splitlines()[-1])
    assert d["first"] >= 1 and d["second"] == 0
    assert d["threads"] and set(d["threads"]) == {1}, d


def test_serial_future_holds_result_or_exception():
    ex = SerialExecutor()
    assert ex.submit(pow, 2, 5).result() == 32
    fut = ex.submit(int, "x")
    assert isinstance(fut.exception(), ValueError)


def test_serial_lets_keyboard_interrupt_through():
    def stop():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        SerialExecutor().submit(stop)


@pytest.mark.parametrize("kwargs, msg", [
    ({"kind": "nope"}, "unknown executor"),
    ({"kind": "process", "scheduler": "tcp://x:1"}, "--scheduler needs --executor dask"),
    ({"kind": "process", "workers": 0}, "at least 1"),
])
def test_bad_executor_arguments(kwargs, msg):
    with pytest.raises(BenchsuiteError, match=msg):
        make_executor(**kwargs)


def test_unreachable_dask_scheduler_is_one_error():
    t0 = time.perf_counter()
    with pytest.raises(BenchsuiteError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:1"):
        DaskExecutor("tcp://127.0.0.1:1", timeout=1.0)
    assert time.perf_counter() - t0 < 15


def test_process_pool_survives_a_dead_worker():
    ex = ProcessExecutor(2)
    try:
        assert ex.submit(pow, 3, 2).result(timeout=60) == 9
        with pytest.raises(cf.process.BrokenProcessPool):
            ex.submit(os._exit, 3).result(timeout=60)
        ex.restart()
        assert ex.submit(pow, 2, 3).result(timeout=60) == 8
    finally:
        ex.shutdown()


def test_workers_take_the_sweep_calls_id_of_their_pool_not_of_the_fork_server(monkeypatch):
    """The fork server keeps the environment of its own start; a pool made later in the same process
    (a second sweep call) must give its workers that call's id, and none where the call has none."""
    from benchsuite.executors import PIECE_ENV

    seen = []
    for value in ("call-1", None, "call-3"):
        if value is None:
            monkeypatch.delenv(PIECE_ENV, raising=False)
        else:
            monkeypatch.setenv(PIECE_ENV, value)
        ex = ProcessExecutor(1)
        try:
            seen.append(ex.submit(os.getenv, PIECE_ENV).result(timeout=60))
        finally:
            ex.shutdown()
    assert seen == ["call-1", None, "call-3"]


def test_an_interrupted_pool_ends_its_running_workers():
    """``shutdown(wait=False, cancel_futures=True)`` (what an interrupted sweep calls) ends a worker
    that is running a unit; the standard pool would leave it running, and the interpreter's exit
    would wait for it (a 3D unit: an hour)."""
    ex = ProcessExecutor(1)
    ex.submit(time.sleep, 120)
    t0 = time.perf_counter()
    while not ex._pool._processes and time.perf_counter() - t0 < 30:
        time.sleep(0.05)
    procs = list(ex._pool._processes.values())
    time.sleep(0.5)              # the sleep is running
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.join(timeout=10)
        assert not proc.is_alive()
