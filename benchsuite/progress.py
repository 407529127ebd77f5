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
