import os
import tempfile

import pytest

# Keep caches (steady states, compiled kernels) out of the user's home during tests.
os.environ.setdefault("BENCHSUITE_CACHE_DIR", os.path.join(tempfile.gettempdir(), "benchsuite-test-cache"))


from benchsuite.executors import limit_blas_threads  # noqa: E402

limit_blas_threads(1)  # as the CLI and the sweep workers do: BLAS threads only slow the small matrices


@pytest.fixture(scope="session")
def registry():
    from benchsuite.plugins import default_registry

    return default_registry()


@pytest.fixture(autouse=True)
def _progress_logger_as_it_was():
    """``benchsuite.cli.main`` run in-process (without ``--json``) gives the ``benchsuite.progress``
    logger a handler on the test's captured stderr and stops it propagating: restore the logger after
    each test, so that a later test neither writes to a closed stream nor misses the records that
    ``caplog`` (a handler on the root logger) collects."""
    import logging

    logger = logging.getLogger("benchsuite.progress")
    handlers, propagate, level = list(logger.handlers), logger.propagate, logger.level
    yield
    logger.handlers[:] = handlers
    logger.propagate, logger.level = propagate, level
