"""Where the independent units of a sweep run: ``serial``, ``process`` (local workers) or ``dask``.

Every executor offers the :class:`concurrent.futures.Executor` face the sweep needs (``submit``
returning a :class:`concurrent.futures.Future`, ``shutdown``) plus ``n_workers`` and
``restart()``, so the sweep's scheduling loop is one piece of code for all three.

- ``serial``: runs each unit in the calling process at submit time; the only executor that can
  take a custom :class:`~benchsuite.plugins.Registry` (a throwaway plugin registered at run time).
- ``process``: a :class:`~concurrent.futures.ProcessPoolExecutor` of as many workers as cores, from
  a ``forkserver`` that has imported the sweep module once (so a worker starts in milliseconds, and
  no worker is forked from a process that runs a progress-display thread).  A worker that dies breaks
  the pool (``BrokenProcessPool``); :meth:`ProcessExecutor.restart` gives a fresh one.
- ``dask``: :class:`distributed.Client` on ``scheduler`` (``tcp://HOST:PORT``) or on a
  :class:`distributed.LocalCluster` of one single-threaded worker per core; ``Client.get_executor``
  gives the futures.

Each worker runs the linear algebra single-threaded (:func:`limit_blas_threads`): the matrices of
a coupled step are tiny, and OpenBLAS's own threads make them many times slower, on two cores
(measured: 21 us a step single-threaded against 70-115 us with OpenBLAS's default threads, and a
matrix-pencil identification 3 ms against 0.5-1.8 s).  It also makes the arithmetic, and so the
results, the same whichever executor runs a unit.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import logging
import multiprocessing
import os
import time
from typing import Any, Callable

from benchsuite.api import BenchsuiteError

EXECUTORS = ("serial", "process", "dask")
_BLAS_SETTERS = ("openblas_set_num_threads", "openblas_set_num_threads64_",
                 "scipy_openblas_set_num_threads", "scipy_openblas_set_num_threads64_",
                 "MKL_Set_Num_Threads", "mkl_set_num_threads")
_blas_limited = False


def limit_blas_threads(n: int = 1) -> int:
    """Set the thread count of every loaded BLAS (OpenBLAS, MKL) to ``n``; returns how many were set.

    Uses ``threadpoolctl`` where installed, else the libraries' own setters found through
    ``/proc/self/maps``.  Idempotent and cheap after the first call in a process.
    """
    global _blas_limited
    if _blas_limited:
        return 0
    import numpy  # noqa: F401  (load the BLAS before looking for it)
    import scipy.linalg  # noqa: F401

    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(n)
        _blas_limited = True
        return 1
    except ImportError:
        pass
    count = 0
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if ("blas" in ln.lower() or "mkl" in ln.lower())
                            and ln.split()[-1].startswith("/")})
    except OSError:
        paths = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for sym in _BLAS_SETTERS:
            fn = getattr(lib, sym, None)
            if fn is not None:
                fn(ctypes.c_int(n))
                count += 1
    _blas_limited = True
    return count


#: The environment variable that tells a flow solver with threads of its own how many a worker may use
#: (its share of the machine's cores); a solver's own variable, where set, comes first.
THREADS_ENV = "BENCHSUITE_THREADS"


def worker_threads(workers: int) -> int:
    """The cores each of ``workers`` local workers may give a flow solver's own threads: the machine's
    cores shared out, at least one (two workers each running a solver on every core would run twice
    as many threads as there are cores)."""
    return max(1, (os.cpu_count() or 1) // max(1, int(workers)))


#: the variables a local worker takes from the process that made its pool when the pool starts (the
#: ``forkserver`` keeps the environment of its own start, which may be an earlier call's): the sweep
#: call's id its records carry (:mod:`benchsuite.sweep.pieces`)
PIECE_ENV = "BENCHSUITE_PIECE"
WORKER_ENV = (PIECE_ENV,)


def _worker_init(parent: tuple[int, str] | None = None, threads: int | None = None, env: dict | None = None) -> None:
    """A pool worker's set-up: single-threaded BLAS, its share of the cores for a flow solver's threads
    (``THREADS_ENV``, unless the user set it), the parent's ``WORKER_ENV`` (``env``: set, or unset
    where ``None``), and a watcher that ends the worker once the
    process that made the pool is gone (a killed sweep must not leave workers computing; with the
    ``forkserver`` method a worker's parent is the fork server, so ``PR_SET_PDEATHSIG`` would not do)."""
    limit_blas_threads(1)
    for name, value in (env or {}).items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
    if threads is not None:
        os.environ.setdefault(THREADS_ENV, str(int(threads)))
    if parent is not None:
        import threading

        threading.Thread(target=_exit_when_gone, args=parent, name="benchsuite-parent-watch", daemon=True).start()


_UNKNOWN = "unknown"


def _start_time(pid: int) -> str | None:
    """The start time of a process (``/proc/<pid>/stat`` field 22): a pid and its start time name one
    process even after the pid is reused; ``None`` where it is gone (or there is no ``/proc``), and
    ``"unknown"`` where it could not be read this time (too many open files, say)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[19]
    except (FileNotFoundError, ProcessLookupError):
        return None
    except (OSError, IndexError):
        return _UNKNOWN


def process_start_time(pid: int) -> str | None:
    """The start time of process ``pid`` as :func:`_start_time` reads it (with the pid, one process)."""
    return _start_time(pid)


def _exit_when_gone(pid: int, started: str | None, every_s: float = 1.0) -> None:
    while True:
        time.sleep(every_s)
        now = _start_time(pid)
        if now != _UNKNOWN and now != started:  # a read that failed is no sign of the sweep's death
            os._exit(1)


class SerialExecutor(cf.Executor):
    """Runs each unit at submit time in this process; the future comes back already done."""

    kind = "serial"
    n_workers = 1

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as exc:  # noqa: BLE001 - handed back through the future
            fut.set_exception(exc)
        return fut

    def restart(self) -> None:
        pass

    def describe(self) -> str:
        return "serial (this process)"


class ProcessExecutor(cf.Executor):
    """A pool of local worker processes (``forkserver``), restartable after a worker dies."""

    kind = "process"

    def __init__(self, n_workers: int | None = None) -> None:
        self.n_workers = max(1, int(n_workers or os.cpu_count() or 1))
        method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
        self._ctx = multiprocessing.get_context(method)
        if method == "forkserver":
            self._ctx.set_forkserver_preload(["benchsuite.sweep"])
        self._pool = self._new_pool()

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        me = os.getpid()
        return cf.ProcessPoolExecutor(max_workers=self.n_workers, mp_context=self._ctx, initializer=_worker_init,
                                      initargs=((me, _start_time(me)), worker_threads(self.n_workers),
                                                {name: os.environ.get(name) for name in WORKER_ENV}))

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        return self._pool.submit(fn, *args, **kwargs)

    def restart(self) -> None:
        """Replace a broken pool (a worker died) by a fresh one."""
        try:
            self._pool.shutdown(wait=False, cancel_futures=True)
        except Exception:  # noqa: BLE001 - a broken pool may complain while shutting down
            pass
        self._pool = self._new_pool()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """As the standard pool's; with ``wait=False`` and ``cancel_futures`` (an interrupted sweep) the
        workers are ended too: a unit running in one would go on to its end (an hour, for a 3D
        search), and the interpreter's exit waits for it.  A run it leaves goes on from its last save
        (:mod:`benchsuite.resume`) when the sweep is started again."""
        running = getattr(self._pool, "_processes", None) or {}    # the standard pool's own record of its workers
        procs = list(running.values()) if cancel_futures and not wait else []
        self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()

    def describe(self) -> str:
        return f"process ({self.n_workers} local workers)"


class DaskExecutor(cf.Executor):
    """A Dask ``distributed`` client: on ``scheduler`` if given, else on a local cluster."""

    kind = "dask"

    def __init__(self, scheduler: str | None = None, n_workers: int | None = None, *,
                 processes: bool = True, timeout: float = 5.0) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise BenchsuiteError("--executor dask needs the dask extra: pip install 'benchsuite[dask]'") from None
        for name in ("distributed", "distributed.worker", "distributed.nanny", "distributed.scheduler"):
            logging.getLogger(name).setLevel(logging.ERROR)
        self.scheduler = scheduler
        self._cluster = None
        self._threads = None                 # a remote cluster's machines and workers are not known here
        if scheduler:
            try:
                self._client = Client(scheduler, timeout=timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                raise BenchsuiteError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        else:
            n = max(1, int(n_workers or os.cpu_count() or 1))
            self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes,
                                         dashboard_address=None)
            self._client = Client(self._cluster)
            self._threads = worker_threads(n)
        info = self._client.scheduler_info()
        workers = info.get("workers", {})
        self.n_workers = max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()) or 1)
        self._executor = self._client.get_executor(pure=False)

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        return self._executor.submit(_dask_task, self._threads, fn, *args, **kwargs)

    def restart(self) -> None:
        pass

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        try:
            self._client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()

    def describe(self) -> str:
        where = self.scheduler or "a local cluster"
        return f"dask ({self.n_workers} worker threads on {where})"


def _dask_task(threads: int | None, fn: Callable, /, *args: Any, **kwargs: Any) -> Any:
    _worker_init(threads=threads)
    return fn(*args, **kwargs)


def make_executor(kind: str = "process", *, workers: int | None = None, scheduler: str | None = None,
                  dask_processes: bool = True) -> cf.Executor:
    """The executor called ``kind``; bad names and unreachable schedulers are a :class:`BenchsuiteError`."""
    if kind not in EXECUTORS:
        raise BenchsuiteError(f"unknown executor {kind!r}; known: {', '.join(EXECUTORS)}")
    if scheduler and kind != "dask":
        raise BenchsuiteError(f"--scheduler needs --executor dask (got --executor {kind})")
    if workers is not None and workers < 1:
        raise BenchsuiteError(f"--workers must be at least 1, got {workers}")
    if kind == "serial":
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    return DaskExecutor(scheduler, workers, processes=dask_processes)
