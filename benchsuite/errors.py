"""Errors and exit codes: the one module every layer may import (pytest's ``ExitCode``).

A :class:`BenchsuiteError` is a user-facing error (bad input, unknown name, malformed case): the
command line prints it on one line and exits with :attr:`ExitCode.USAGE_ERROR`.
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0
    FAILED = 1          # the command ran but its job failed (a run that raised, a search that found nothing)
    USAGE_ERROR = 2     # bad input: unknown names, bad values, malformed case files
    INTERNAL_ERROR = 3
    INTERRUPTED = 130


class BenchsuiteError(Exception):
    """A user-facing error: bad input, unknown name, malformed case.  The CLI prints it on one line."""


class SettingsError(BenchsuiteError):
    """A setting that a plugin does not declare, or a value of the wrong type."""


class UsageError(BenchsuiteError):
    """A command line that does not parse, or an option value that does not make sense."""
