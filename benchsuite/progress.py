"""Progress notes of long work, for whoever shows them (core: a flow solver may send them).

A plugin or the framework calls :func:`note` at each phase of a long job (a mesh built, kernels
compiled, a steady state's residual every few hundred iterations, a run's steps); the notes go to the
``benchsuite.progress`` logger at INFO level, which the command line shows on stderr (one line a
note, in a terminal and in a log alike) unless ``--json`` asks for silence.  Libraries that use
benchsuite see nothing unless they configure that logger.
"""

from __future__ import annotations

import logging

LOGGER = logging.getLogger("benchsuite.progress")


def note(message: str) -> None:
    """One line of progress."""
    LOGGER.info(message)


def enabled() -> bool:
    """Whether anyone shows the notes (so that a caller may skip building an expensive one)."""
    return LOGGER.isEnabledFor(logging.INFO)


def step_notes(label: str, every_s: float = 120.0, clock=None):
    """A ``simulate`` ``on_step`` callback that notes a long run's progress at most every ``every_s``
    seconds: the step, the pseudo-iterations a step since the run began, the elapsed time and the
    time left at that pace (``label: step 2000/8320 (24 %), 27.1 pseudo-iterations a step, 31 min,
    about 98 min left``).  ``clock`` (seconds, for tests) defaults to ``time.perf_counter``."""
    import time

    clock = clock or time.perf_counter
    start: dict = {}

    def on_step(step: int, total: int, _state, counters) -> None:
        now = clock()
        if not start:
            start.update(t=now, last=now, step=step, pseudo=counters.pseudo_iterations)
            return
        if now - start["last"] < every_s or not enabled():
            return
        start["last"] = now
        done, took = step - start["step"], now - start["t"]
        per = (counters.pseudo_iterations - start["pseudo"]) / max(done, 1)
        left = took / max(done, 1) * (total - step)
        note(f"{label}: step {step}/{total} ({100 * step // total} %), {per:.1f} pseudo-iterations a step, "
             f"{took / 60:.0f} min, about {left / 60:.0f} min left")

    return on_step
