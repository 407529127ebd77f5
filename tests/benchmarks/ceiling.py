"""The machine's own thread-scaling ceiling: a plain compute-bound Taichi loop (no memory traffic to
speak of), run as a script in a fresh process; prints its iterations per second as JSON.

``BENCHSUITE_TAICHI_THREADS`` sets the threads, as for the solver's kernels.
"""

import json
import time

from benchsuite_plugins.flow.euler2d import ensure_taichi

N = 400_000

if __name__ == "__main__":
    ensure_taichi()
    import taichi as ti

    x = ti.field(ti.f64, shape=N)

    @ti.kernel
    def work():
        ti.loop_config(block_dim=16384)
        for i in range(N):
            a = ti.cast(i, ti.f64) * 1e-6
            for _ in range(40):
                a = ti.sqrt(a * a + 1.0) - 0.5 * a
            x[i] = a

    work()
    ti.sync()
    best = 1e9
    for _ in range(7):
        t = time.perf_counter()
        work()
        ti.sync()
        best = min(best, time.perf_counter() - t)
    print(json.dumps(dict(rate=N / best)))
