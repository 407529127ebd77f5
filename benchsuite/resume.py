"""Resumable runs: a long coupled run's whole state, saved every few minutes, so that a run stopped
part way (a stop of the machine, a kill) goes on from its last save in a later process.

:func:`benchsuite.simulate.simulate` takes a :class:`RunCheckpoint`; every ``every_s`` seconds of the
run (or ``every_steps`` steps) it saves the flow solver's state (:meth:`FlowSolver.checkpoint`), the
coupling scheme's (its attributes but the flow solver: histories, start-up levels, step index), the
time histories so far, the work counters and the wall and CPU time so far.  A later call of the
same run (the same ``key``: the caller's name for everything the run depends on, a stored unit's key
say) restores them after its set-up and continues with the next step, so that its result is the
one the uninterrupted run gives, bit for bit (the flow solvers' ``restore`` replays a step bitwise).
The file goes when the run ends, whether it completed or diverged.  A file of another key, or one
that cannot be read, is ignored (and replaced at the next save).

The files live in the cache (``$BENCHSUITE_CACHE_DIR/runs/``), not in a results store: a 3D flow
state is megabytes, and a checkpoint is a convenience of one machine, never a result.
"""

from __future__ import annotations

import os
import pickle
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any, Callable

__all__ = ["RunCheckpoint", "run_checkpoint"]

#: seconds of a run between two saves, unless ``$BENCHSUITE_CHECKPOINT_S`` says otherwise (``0``: after
#: every step; ``inf``: never)
EVERY_S = 600.0


class RunCheckpoint:
    """Where one run saves its state and when (module notes)."""

    def __init__(self, path: str | Path, key: str, every_s: float = EVERY_S, every_steps: int | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.path, self.key = Path(path), str(key)
        self.every_s, self.every_steps, self.clock = float(every_s), every_steps, clock
        self._last = clock()
        self.saves = 0
        self.enabled = True

    def load(self) -> dict | None:
        """The saved state of this run, or ``None`` (no file, another run's, unreadable)."""
        try:
            with open(self.path, "rb") as fh:
                doc = pickle.load(fh)
        except FileNotFoundError:
            return None
        except Exception as exc:  # noqa: BLE001 - a truncated or foreign file is no state to resume
            warnings.warn(f"{self.path}: not a readable run checkpoint ({type(exc).__name__}); the run starts over",
                          stacklevel=2)
            return None
        return doc if isinstance(doc, dict) and doc.get("key") == self.key else None

    def due(self, step: int) -> bool:
        """Whether to save after ``step``."""
        if not self.enabled:
            return False
        if self.every_steps is not None:
            return step % int(self.every_steps) == 0
        return self.clock() - self._last >= self.every_s

    def save(self, state: dict[str, Any]) -> None:
        """Write ``state`` (with the key) through a temporary file and a rename; a state that cannot
        be pickled (a flow solver whose checkpoint holds live objects) turns saving off with a warning."""
        try:
            data = pickle.dumps(dict(state, key=self.key), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            self.enabled = False
            warnings.warn(f"run checkpoints off: the run's state cannot be saved ({exc})", stacklevel=2)
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self._last = self.clock()
        self.saves += 1

    # -- a coupled run's state ------------------------------------------------------------------
    def save_run(self, step: int, flow, scheme, E, F, done: tuple, wall_s: float, cpu_s: float) -> None:
        """Save a run after ``step``: the flow's and the scheme's state, the histories up to it, the
        work ``done`` (fluid solves, pseudo-iterations, fluid seconds) and the wall and CPU time so far."""
        self.save({"step": int(step), "flow": flow.checkpoint(),
                   "scheme": {k: v for k, v in vars(scheme).items() if k != "flow"},
                   "E": E[:step + 1].copy(), "F": F[:step + 1].copy(), "counters": tuple(done),
                   "wall": float(wall_s), "cpu": float(cpu_s)})

    def resume(self, flow, scheme, E, F) -> dict | None:
        """Restore a saved run into the set-up ``flow`` and ``scheme`` and the histories ``E``, ``F``
        (of the run's whole length); the saved record (its ``step``, ``counters``, ``wall``, ``cpu``),
        or ``None`` where there is none to resume."""
        saved = self.load()
        if saved is None or len(saved["E"]) > len(E):
            return None
        flow.restore(saved["flow"])
        vars(scheme).update(saved["scheme"])
        n = len(saved["E"])
        E[:n], F[:n] = saved["E"], saved["F"]
        return saved

    def clear(self) -> None:
        """The run ended: its file goes."""
        self.path.unlink(missing_ok=True)


def run_checkpoint(kind: str, config: dict, **kwargs: Any) -> RunCheckpoint:
    """The checkpoint in the cache (``runs/<kind>-<hash>.pkl``) of the run that ``config`` (a JSON
    object of everything the run depends on: a stored unit's configuration) describes."""
    import hashlib
    import json

    from benchsuite.config import cache_dir

    digest = hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:24]
    key = f"{kind}-{digest}"
    kwargs.setdefault("every_s", float(os.environ.get("BENCHSUITE_CHECKPOINT_S", EVERY_S)))
    return RunCheckpoint(cache_dir() / "runs" / f"{key}.pkl", key, **kwargs)
