"""Taichi's initialisation, its threads and the caches, shared by every finite-volume solver.

Taichi is initialised once per process, lazily, by :func:`ensure_taichi` (the CPU backend unless a
solver's ``arch`` setting asks for CUDA, float64, offline kernel cache under :func:`cache_dir`);
importing a solver package never calls ``ti.init``.

The kernels are written for the CPU's threads: their parallel loops are split into a few tasks a
thread (``taichi_threads``), each a contiguous run of columns or planes.  On CUDA the same code runs
with ``GPU_TASKS`` as its "threads", so that the loops are split into that many tasks (at most one
per plane or column of cells where a loop carries faces along a line): correct, but not a GPU
layout, and not measured on a device (none was lent to this project's sessions so far).
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

__all__ = ["ARCHS", "cache_dir", "code_digest", "ensure_taichi", "planned_threads", "taichi_arch", "taichi_threads"]

#: The backends a solver's ``arch`` setting may name.
ARCHS = ("cpu", "cuda")
#: The parallel width the kernels split their loops for on CUDA (module notes).
GPU_TASKS = 4096

# Taichi prints a banner to stdout when imported and a line when initialised; stdout carries the
# harness's tables and ``--json``, so the banner is switched off (unless the user asks for it) and
# the initialisation line goes to stderr (:func:`ensure_taichi`).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")

_TAICHI_READY = False
_TAICHI_THREADS: int | None = None
_TAICHI_ARCH: str | None = None


def cache_dir() -> Path:
    """The harness's cache directory (:func:`benchsuite.config.cache_dir`: ``$BENCHSUITE_CACHE_DIR``,
    else the user's cache directory), created on demand.  Steady states go under ``<solver>/``,
    Taichi's compiled kernels (its offline cache) under ``taichi/``."""
    from benchsuite.config import cache_dir as harness_cache_dir

    return Path(harness_cache_dir())


def code_digest(package_dir: str | Path, modules: tuple[str, ...]) -> str:
    """SHA-256 (20 hex digits) of the source of ``modules`` in ``package_dir``: any change of the code
    that computes a flow solution (and, conservatively, of its comments) changes it, so a cache keyed
    by it only ever returns what this code computed."""
    import hashlib

    h = hashlib.sha256()
    here = Path(package_dir)
    for name in modules:
        h.update(name.encode() + b"\0" + (here / name).read_bytes() + b"\0")
    return h.hexdigest()[:20]


def ensure_taichi(num_threads: int | None = None, arch: str | None = None) -> None:
    """Initialise Taichi once: float64, offline cache under :func:`cache_dir`, on ``arch``.

    Parameters
    ----------
    num_threads : int, optional
        ``cpu_max_num_threads``; default :func:`planned_threads` of all cores.  Only the first
        call decides: Taichi cannot be re-initialised without losing every field.
    arch : str, optional
        ``cpu`` or ``cuda`` (:data:`ARCHS`); ``None``: whatever the process runs on, else ``cpu``.  A
        process runs on one: asking for the other once Taichi runs is an error, and so is ``cuda``
        where Taichi finds no CUDA device (it would fall back to the CPU without a word).
    """
    from benchsuite.errors import SettingsError

    global _TAICHI_READY, _TAICHI_THREADS, _TAICHI_ARCH
    if arch is not None and arch not in ARCHS:
        raise SettingsError(f"arch: one of {', '.join(ARCHS)}, got {arch!r}")
    if _TAICHI_READY:
        if arch is not None and arch != _TAICHI_ARCH:
            raise SettingsError(f"Taichi runs on {_TAICHI_ARCH} in this process and initialises once: a solver "
                                f"on {arch} needs a process of its own")
        return
    import taichi as ti

    arch = arch or "cpu"
    if num_threads is None:
        num_threads = planned_threads(os.cpu_count() or 1)
    # Taichi's offline-cache key leaves out make_cpu_multithreading_loop (1.7.4,
    # offline_cache_util.cpp), so kernels cached with a different value would be loaded as they
    # were: the directory names the value
    kernel_cache = cache_dir() / "taichi" / ("mcml-off" if arch == "cpu" else arch)
    kernel_cache.mkdir(parents=True, exist_ok=True)
    with contextlib.redirect_stdout(sys.stderr):
        _init(ti, kernel_cache, int(num_threads), arch)
    _TAICHI_READY = True
    got = "cuda" if ti.lang.impl.current_cfg().arch == ti.cuda else "cpu"
    _TAICHI_ARCH = got
    _TAICHI_THREADS = int(num_threads) if got == "cpu" else GPU_TASKS
    if got != arch:
        raise SettingsError("arch=cuda: Taichi finds no CUDA device on this machine (it would run on the CPU); "
                            "use arch=cpu")


def planned_threads(budget: int) -> int:
    """The threads Taichi takes in a process given ``budget`` cores: ``$BENCHSUITE_TAICHI_THREADS``
    where set, else the worker's share a sweep gives it (``$BENCHSUITE_THREADS``), else ``budget``."""
    for name in ("BENCHSUITE_TAICHI_THREADS", "BENCHSUITE_THREADS"):
        env = os.environ.get(name)
        if env:
            return max(1, int(env))
    return max(1, int(budget))


def taichi_arch() -> str | None:
    """The backend Taichi runs on in this process (``None`` before :func:`ensure_taichi`)."""
    return _TAICHI_ARCH


def _init(ti, kernel_cache, num_threads: int, arch: str = "cpu") -> None:
    # make_cpu_multithreading_loop=False: Taichi 1.7's default pass rewrites every CPU range-for as
    # one static chunk per thread of at least 512 iterations (make_cpu_multithreaded_range_for.cpp,
    # ``minimal_block_range``), ignoring ``loop_config(block_dim=...)``: a loop of under 1024
    # iterations, such as the column passes of the kernels, then runs on one thread whatever
    # ``cpu_max_num_threads`` says.  Without the pass, a range-for is split into ``block_dim``
    # tasks that the pool's threads take dynamically (measured here: 16-task loop 1.0x -> 1.9x on
    # two threads; a flat 12 800-iteration loop unchanged).
    ti.init(
        arch=ti.cuda if arch == "cuda" else ti.cpu,
        default_fp=ti.f64,
        default_ip=ti.i32,
        offline_cache=True,
        offline_cache_file_path=str(kernel_cache),
        cpu_max_num_threads=num_threads,
        make_cpu_multithreading_loop=False,
        log_level=ti.WARN,
    )


def taichi_threads() -> int | None:
    """Threads Taichi was initialised with, the parallel width the kernels split their loops for
    (``GPU_TASKS`` on CUDA; ``None`` before :func:`ensure_taichi`)."""
    return _TAICHI_THREADS
