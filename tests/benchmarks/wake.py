"""The cost of one parallel loop on this machine: a kernel of one task per thread of almost no work
(as euler2d's column passes are), run as a script in a fresh process, against the same loop
serialised on the calling thread (``loop_config(serialize=True)``, what the solvers' kernels do on one
thread and on small grids); prints the median microseconds of a call of each as JSON (``us``,
``serial_us``).  Their difference is what waking the thread pool costs a parallel loop, beyond the
launch that every kernel call pays; it bounds the thread scaling of kernels whose loops take a
millisecond or less (the module notes of ``euler2d.kernels``).  A pool of one thread pays it too.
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

    @ti.kernel
    def tiny_serial():
        ti.loop_config(serialize=True)
        for t in range(tasks):
            x[8 * t] += 1.0

    def per_call(f) -> float:
        f()
        ti.sync()
        got = []
        for _ in range(7):
            t0 = time.perf_counter()
            for _ in range(200):
                f()
            ti.sync()
            got.append((time.perf_counter() - t0) / 200)
        return sorted(got)[3] * 1e6

    print(json.dumps(dict(us=per_call(tiny), serial_us=per_call(tiny_serial), tasks=tasks)))
