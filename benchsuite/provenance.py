"""Where and with what a result was computed: the git commit of the code and the machine.

Core: every layer may record it (the store's records, the reports' headers, a flow solver's cached
steady states).
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
from functools import lru_cache
from pathlib import Path

import numpy as np


#: Top-level folders of generated evidence (reports, a results store), not code: changes there do
#: not make the code ``+dirty`` (a sweep writes its manifest under ``reports/`` as it starts).
GENERATED = ("reports", "results")


@lru_cache(maxsize=4)
def git_commit(where: str | None = None) -> str:
    """``HEAD`` of the repository the package is imported from (or the one at ``where``), with
    ``+dirty`` where tracked files outside :data:`GENERATED` have changes; else ``unknown``."""
    here = Path(where) if where is not None else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "--no-optional-locks", "-C", str(here), "status", "--porcelain",
                                "--untracked-files=no", "--", ":(top)",
                                *(f":(exclude,top){d}" for d in GENERATED)],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "") if head else "unknown"


@lru_cache(maxsize=1)
def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine_info() -> dict:
    return {"hostname": socket.gethostname(), "cores": os.cpu_count(), "cpu_model": cpu_model(),
            "platform": platform.platform(), "python": platform.python_version(), "numpy": np.__version__}


# The commit of the code as this process imported it: a long process (a sweep) that saves its first
# record after a later commit would otherwise name that one, which it does not run.
git_commit()
