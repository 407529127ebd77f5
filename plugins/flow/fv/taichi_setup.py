"""Taichi's initialisation, its threads and the caches, shared by every finite-volume solver.

Taichi is initialised once per process, lazily, by :func:`ensure_taichi` (CPU backend, float64,
offline kernel cache under :func:`cache_dir`); importing a solver package never calls ``ti.init``.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

__all__ = ["cache_dir", "code_digest", "ensure_taichi", "taichi_threads"]

# Taichi prints a banner to stdout when imported and a line when initialised; stdout carries the
# harness's tables and ``--json``, so the banner is switched off (unless the user asks for it) and
# the initialisation line goes to stderr (:func:`ensure_taichi`).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")

_TAICHI_READY = False
_TAICHI_THREADS: int | None = None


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


def ensure_taichi(num_threads: int | None = None) -> None:
    """Initialise Taichi once: CPU backend, float64, offline cache under :func:`cache_dir`.

    Parameters
    ----------
    num_threads : int, optional
        ``cpu_max_num_threads``; default ``$BENCHSUITE_TAICHI_THREADS`` or all cores.  Only the first
        call decides: Taichi cannot be re-initialised without losing every field.
    """
    global _TAICHI_READY, _TAICHI_THREADS
    if _TAICHI_READY:
        return
    import taichi as ti

    if num_threads is None:
        env = os.environ.get("BENCHSUITE_TAICHI_THREADS")
        num_threads = int(env) if env else (os.cpu_count() or 1)
    # Taichi's offline-cache key leaves out make_cpu_multithreading_loop (1.7.4,
    # offline_cache_util.cpp), so kernels cached with a different value would be loaded as they
    # were: the directory names the value
    kernel_cache = cache_dir() / "taichi" / "mcml-off"
    kernel_cache.mkdir(parents=True, exist_ok=True)
    with contextlib.redirect_stdout(sys.stderr):
        _init(ti, kernel_cache, int(num_threads))
    _TAICHI_READY = True
    _TAICHI_THREADS = int(num_threads)


def _init(ti, kernel_cache, num_threads: int) -> None:
    # make_cpu_multithreading_loop=False: Taichi 1.7's default pass rewrites every CPU range-for as
    # one static chunk per thread of at least 512 iterations (make_cpu_multithreaded_range_for.cpp,
    # ``minimal_block_range``), ignoring ``loop_config(block_dim=...)``: a loop of under 1024
    # iterations, such as the column passes of the kernels, then runs on one thread whatever
    # ``cpu_max_num_threads`` says.  Without the pass, a range-for is split into ``block_dim``
    # tasks that the pool's threads take dynamically (measured here: 16-task loop 1.0x -> 1.9x on
    # two threads; a flat 12 800-iteration loop unchanged).
    ti.init(
        arch=ti.cpu,
        default_fp=ti.f64,
        default_ip=ti.i32,
        offline_cache=True,
        offline_cache_file_path=str(kernel_cache),
        cpu_max_num_threads=num_threads,
        make_cpu_multithreading_loop=False,
        log_level=ti.WARN,
    )


def taichi_threads() -> int | None:
    """Threads Taichi was initialised with (``None`` before :func:`ensure_taichi`)."""
    return _TAICHI_THREADS
