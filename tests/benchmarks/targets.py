"""The speed targets of the benchmarks, in one place, and the check that holds them.

A benchmark records its measured ratio in ``extra_info`` and calls :func:`hold` with the target's
name: when benchmarks are enabled (``--benchmark-enable``: the timings are real) a ratio below its
target fails the benchmark, so a regression shows as a failure rather than a number no one reads.
With benchmarks disabled (the default of the test suite) the timed function runs once and nothing is
asserted.  Each target names its source.
"""

from __future__ import annotations

#: name -> (minimum, source)
TARGETS: dict[str, tuple[float, str]] = {
    # issue 4 / issue 16: the Taichi residual at least 10x the vectorised numpy one, measured interleaved
    "euler2d.residual_vs_numpy": (10.0, "issue 4: Taichi residual >= 10x the numpy residual"),
    # issue 16: two threads against one reach 90 % of what a plain compute-bound Taichi loop reaches in
    # the same run (the machine's own ceiling that day), or 1.8x outright
    "euler2d.two_threads_of_ceiling": (0.9, "issue 16: two threads >= 90 % of the plain Taichi loop's ratio"),
    # the paper's Table 2: HLM4 advances the flow once a step, IALM4 twice, so an HLM4 step is the
    # cheaper.  Not by the factor 2 of the fluid solves: IALM4's corrector restarts the dual-time
    # iterations from its predictor's flow, and converges in fewer cycles (measured 1.17x on the coarse
    # Isogai mesh at N = 40, at 3ef0c34); the target says the cheaper, with 5 % for the machine's noise
    "euler2d.ialm4_step_over_hlm4_step": (1.05, "Zhang, Jiang & Ye (2007), Table 2: one fluid solve a step against two"),
    # issue 16: the 3D residual on one thread at least 10x numpy, and 15 M cell residuals a second
    "euler3d.residual_vs_numpy": (10.0, "issue 16: the 3D Taichi residual >= 10x the numpy residual"),
    "euler3d.mcells_per_s_one_thread": (15.0, "issue 16: the 3D residual >= 15 M cells/s on one thread"),
    # issue 16: the pseudo-time iteration of the coarse wing on two threads against one, as euler2d's
    "euler3d.two_threads_of_ceiling": (0.9, "issue 16: two threads >= 90 % of the plain Taichi loop's ratio"),
}


def hold(benchmark, name: str, value: float) -> None:
    """Record ``value`` as ``extra_info['target:<name>']`` and fail if it is below the target (only
    with real timings)."""
    minimum, source = TARGETS[name]
    benchmark.extra_info[f"target:{name}"] = {"measured": value, "minimum": minimum, "source": source}
    if getattr(benchmark, "disabled", True):
        return
    assert value >= minimum, f"{name}: measured {value:.3g}, below the target {minimum:g} ({source})"
