"""Two residuals timed side by side: rounds alternate a batch of Taichi calls with one numpy call on the
same state, each side after an untimed call of its own (the other side's round leaves the caches, and
Taichi's thread pool, cold), so that both see the same machine; per-round times, medians taken by the
caller."""

import time


def interleaved(taichi_call, numpy_call, sync, rounds: int, batch: int) -> tuple[list[float], list[float]]:
    """``(taichi_seconds, numpy_seconds)`` a call, one entry a round."""
    tt, tn = [], []
    for _ in range(rounds):
        taichi_call()                   # untimed: numpy's round leaves the caches cold
        sync()
        t0 = time.perf_counter()
        for _ in range(batch):
            taichi_call()
        sync()
        t1 = time.perf_counter()
        numpy_call()                    # untimed, likewise
        t2 = time.perf_counter()
        numpy_call()
        t3 = time.perf_counter()
        tt.append((t1 - t0) / batch)
        tn.append(t3 - t2)
    return tt, tn
