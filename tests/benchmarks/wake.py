"""The cost of one parallel loop on this machine: a kernel of two tasks of almost no work (one per
thread, as euler2d's column passes are), run as a script in a fresh process; prints the microseconds
a call takes as JSON.  With ``BENCHSUITE_TAICHI_THREADS=1`` the loop runs on the calling thread; with
more, the call wakes the thread pool, which is what bounds the thread scaling of a kernel whose loops
take a millisecond or less (the module notes of ``euler2d.kernels``).
"""

import json
import time

from benchsuite_plugins.flow.euler2d import ensure_taichi, taichi_threads

if __name__ == "__main__":
    ensure_taichi()
    import taichi as ti

    tasks = max(taichi_threads() or 1, 1)
    x = ti.field(ti.f64, shape=64)

    @ti.kernel
    def tiny():
        ti.loop_config(block_dim=1)
        for t in range(tasks):
            x[8 * t] += 1.0

    tiny()
    ti.sync()
    best = 1e9
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(200):
            tiny()
        ti.sync()
        best = min(best, (time.perf_counter() - t0) / 200)
    print(json.dumps(dict(us=best * 1e6, tasks=tasks)))
