"""Resumable runs: a long coupled run's whole state, saved every few minutes, so that a run stopped
part way (a stop of the machine, a kill) goes on from its last save in a later process.

:func:`benchsuite.simulate.simulate` takes a :class:`RunCheckpoint`; every ``every_s`` seconds of the
run (or ``every_steps`` steps) it saves the flow solver's state (:meth:`FlowSolver.checkpoint`), the
coupling scheme's (its attributes but the flow solver: histories, start-up levels, step index), the
time histories so far, the work counters and the wall and CPU time so far.  A later call of the
same run (the same ``key``: the caller's name for everything the run depends on, a stored unit's key
say) restores them after its set-up and continues with the next step, so that its result is the
one the uninterrupted run gives, bit for bit (the flow solvers' ``restore`` replays a step bitwise).
The file goes when the run ends, whether it completed or diverged, unless the checkpoint is
``hold``-ing: then the run's end replaces the file with a small record of its result (histories,
work, times, status; no flow state), which a later call of the same run returns without a step, and
the caller removes it once it has stored the result (:func:`until_stored`, :func:`forget`), so that
a kill between the end of a run and the storing of its result loses nothing.  A file of another
key, or one that cannot be read, is ignored (and replaced at the next save); a temporary file left
by a kill during a save goes at a later save, once it is an hour old (a younger one may be another
process's save in progress).

The files live in the cache (``$BENCHSUITE_CACHE_DIR/runs/``), not in a results store: a 3D flow
state is megabytes, and a checkpoint is a convenience of one machine, never a result.  Beside each
save of a run that says what it is (:func:`run_checkpoint`'s ``config``) a small JSON file says how
far it got (its configuration, step, steps and fluid solves so far), so that a sweep's plan counts
the work a stopped run has left for the next call (:func:`saved_progress`).
"""

from __future__ import annotations

import logging
import os
import pickle
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

__all__ = ["RunCheckpoint", "fits", "forget", "layout", "run_checkpoint", "saved_progress", "until_stored"]

LOG = logging.getLogger("benchsuite.resume")   # a sweep hands the ``benchsuite`` logger's warnings back

#: seconds of a run between two saves, unless ``$BENCHSUITE_CHECKPOINT_S`` says otherwise (``0``: after
#: every step; ``inf``: never)
EVERY_S = 600.0
#: seconds after which a save's temporary file is taken for one a kill left behind
STALE_TMP_S = 3600.0


class RunCheckpoint:
    """Where one run saves its state and when (module notes)."""

    def __init__(self, path: str | Path, key: str, every_s: float = EVERY_S, every_steps: int | None = None,
                 clock: Callable[[], float] = time.perf_counter, about: dict | None = None) -> None:
        self.path, self.key, self.about = Path(path), str(key), about
        self.every_s, self.every_steps, self.clock = float(every_s), every_steps, clock
        self._last = clock()
        self.saves = 0
        self.enabled = True
        self.hold = False         # keep the run's result at its end, for the caller to clear once stored

    def _off(self, why: str) -> None:
        self.enabled = False
        LOG.warning(f"run checkpoints off for {self.path.name}: {why}; the run goes on without")

    def load(self) -> dict | None:
        """The saved state of this run, or ``None`` (no file, another run's, unreadable)."""
        try:
            with open(self.path, "rb") as fh:
                doc = pickle.load(fh)
        except FileNotFoundError:
            return None
        except Exception as exc:  # noqa: BLE001 - a truncated or foreign file is no state to resume
            LOG.warning(f"{self.path}: not a readable run checkpoint ({type(exc).__name__}); the run starts over")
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
        """Write ``state`` (with the key) through a temporary file, ``fsync`` and a rename.  A state
        that cannot be pickled, or a cache that cannot be written (full, read-only), turns saving off
        with a warning: the run goes on, only not resumable."""
        try:
            data = pickle.dumps(dict(state, key=self.key), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            return self._off(f"its state cannot be saved ({exc})")
        tmp = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            _prune_temporary(self.path)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.path)
            if self.about is not None:
                self._write_progress(state)
        except OSError as exc:
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
            return self._off(f"{exc}")
        except BaseException:
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
            raise
        self._last = self.clock()
        self.saves += 1

    @property
    def progress_path(self) -> Path:
        return self.path.with_suffix(".json")

    def _write_progress(self, state: dict) -> None:
        import json

        doc = {"about": self.about, "step": int(state.get("step", 0)), "steps": int(state.get("steps", 0)),
               "fluid_solves": float((state.get("counters") or (0,))[0]), "ended": "ended" in state}
        tmp = self.progress_path.with_name(f".{self.progress_path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(doc, sort_keys=True, default=str))
        os.replace(tmp, self.progress_path)

    # -- a coupled run's state ------------------------------------------------------------------
    def save_run(self, step: int, flow, scheme, E, F, done: tuple, wall_s: float, cpu_s: float) -> None:
        """Save a run after ``step``: the flow's and the scheme's state, the histories up to it, the
        work ``done`` (fluid solves, pseudo-iterations, fluid seconds), the wall and CPU time so far,
        and what the state's layout is and which commit wrote it."""
        from benchsuite.provenance import git_commit

        token = flow.checkpoint()
        state = _scheme_state(scheme)
        self.save({"step": int(step), "steps": len(E) - 1, "flow": token, "scheme": state, "E": E[:step + 1].copy(),
                   "F": F[:step + 1].copy(), "counters": tuple(done), "wall": float(wall_s), "cpu": float(cpu_s),
                   "layout": {"flow": [type(flow).__qualname__, layout(token)],
                              "scheme": [type(scheme).__qualname__, layout(state)]},
                   "commit": git_commit()})

    def save_end(self, last: int, scheme, E, F, done: tuple, wall_s: float, cpu_s: float, status: str,
                 reason: str) -> None:
        """The run ended at step ``last`` with ``status`` and ``reason``: keep its result (no flow
        state; the scheme's, for its start-up counts) where the checkpoint holds, else remove the
        file.  Tried even where a mid-run save failed: this one is small and plain."""
        from benchsuite.provenance import git_commit

        if not self.hold:
            return self.clear()
        self.enabled = True
        self.save({"step": int(last), "steps": len(E) - 1, "ended": [str(status), str(reason), int(last)],
                   "E": E[:last + 1].copy(),
                   "F": F[:last + 1].copy(), "scheme": _scheme_state(scheme), "counters": tuple(done),
                   "wall": float(wall_s), "cpu": float(cpu_s), "commit": git_commit()})

    def resume(self, flow, scheme, E, F) -> dict | None:
        """Restore a saved run into the set-up ``flow`` and ``scheme`` and the histories ``E``, ``F``
        (of the run's whole length); the saved record (its ``step``, ``counters``, ``wall``, ``cpu``,
        ``commit``), or ``None`` where there is none to resume.  A save whose layout (the flow's and
        the scheme's classes, the names, shapes and types of their state) is not what this code
        makes, as after a change of a solver's state, is dropped: the run starts over."""
        saved = self.load()
        if saved is None:
            return None
        if "ended" in saved and len(saved["E"]) <= len(E):    # the run's result, kept until it is stored
            vars(scheme).update(saved.get("scheme", {}))
            n = len(saved["E"])
            E[:n], F[:n] = saved["E"], saved["F"]
            return saved
        want = {"flow": [type(flow).__qualname__, layout(flow.checkpoint())],
                "scheme": [type(scheme).__qualname__, layout(_scheme_state(scheme))]}
        lay = saved.get("layout")           # none in the saves of fd9a6bc, the first version: taken as they are
        if (lay is not None and not fits(lay, want)) or len(saved["E"]) > len(E):
            LOG.warning(f"{self.path.name}: a save of another layout (older code?); the run starts over")
            self.clear()
            return None
        flow.restore(saved["flow"])
        vars(scheme).update(saved["scheme"])
        n = len(saved["E"])
        E[:n], F[:n] = saved["E"], saved["F"]
        return saved

    def clear(self) -> None:
        """The run ended: its file goes."""
        try:
            self.path.unlink(missing_ok=True)
            self.progress_path.unlink(missing_ok=True)
        except OSError as exc:
            LOG.warning(f"{self.path}: could not remove a run checkpoint ({exc})")


def _prune_temporary(path: Path) -> None:
    """Remove the temporary files of ``path``'s saves that a kill left (an hour old or more)."""
    now = time.time()
    for stale in path.parent.glob(f".{path.name}.*.tmp"):
        try:
            if now - stale.stat().st_mtime >= STALE_TMP_S:
                stale.unlink(missing_ok=True)
        except OSError:
            pass


@contextmanager
def until_stored(kind: str, config: dict, fresh: bool = False, **kwargs: Any) -> Iterator[RunCheckpoint]:
    """The holding checkpoint of a run (:func:`run_checkpoint`), removed when the body (the run and
    the storing of its result) returns; kept where it raises or is interrupted, so that the next call
    resumes the run, or takes its result, from it.  ``fresh`` (a recomputation asked for, ``--force``)
    drops any earlier save first: the run starts over."""
    ck = run_checkpoint(kind, config, **kwargs)
    if fresh:
        ck.clear()
    ck.hold = True
    yield ck
    ck.clear()


def forget(kind: str, config: dict) -> None:
    """Remove a run's checkpoint, its result now stored elsewhere (a sweep's parent, after storing what
    its worker's holding run returned; on this machine's cache only)."""
    run_checkpoint(kind, config).clear()


def _scheme_state(scheme) -> dict:
    """A coupling scheme's state: its attributes but the flow solver it drives."""
    return {k: v for k, v in vars(scheme).items() if k != "flow"}


def layout(obj: Any) -> Any:
    """The shape of a state, not its values: dict keys, array shapes and dtypes, the types of the
    rest (a sequence only as one: a history's length grows during a run; ``None`` as ``"any"``: a
    cache made later in a run), so that a save can be told to fit the code that would restore it."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): layout(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return "sequence"
    if isinstance(obj, np.ndarray):
        return ["ndarray", list(obj.shape), str(obj.dtype)]
    return "any" if obj is None else type(obj).__name__


def fits(saved: Any, wanted: Any) -> bool:
    """Whether a saved :func:`layout` fits the one this code makes at a run's set-up: ``"any"`` fits
    anything, a saved dict may hold more keys (state made during the run) but not fewer."""
    if saved == "any" or wanted == "any":
        return True
    if isinstance(saved, dict) and isinstance(wanted, dict):
        return wanted.keys() <= saved.keys() and all(fits(saved[k], wanted[k]) for k in wanted)
    if isinstance(saved, list) and isinstance(wanted, list) and saved and saved[0] != "ndarray":
        return len(saved) == len(wanted) and all(fits(a, b) for a, b in zip(saved, wanted))
    return saved == wanted


def run_checkpoint(kind: str, config: dict, **kwargs: Any) -> RunCheckpoint:
    """The checkpoint in the cache (``runs/<kind>-<hash>.pkl``) of the run that ``config`` (a JSON
    object of everything the run depends on: a stored unit's configuration) describes."""
    import hashlib
    import json

    from benchsuite.config import cache_dir

    digest = hashlib.sha256(json.dumps(config, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:24]
    key = f"{kind}-{digest}"
    kwargs.setdefault("every_s", float(os.environ.get("BENCHSUITE_CHECKPOINT_S", EVERY_S)))
    try:
        where = cache_dir() / "runs"
    except OSError as exc:                 # no cache to be had: the run is not resumable, and says so
        where = Path(tempfile.gettempdir()) / "benchsuite-runs"
        LOG.warning(f"no cache for run checkpoints ({exc}); using {where}")
    return RunCheckpoint(where / f"{key}.pkl", key, about=config, **kwargs)


def saved_progress() -> list[dict]:
    """How far each run saved in this machine's cache got: ``{"about": its configuration, "step",
    "steps", "fluid_solves", "ended"}`` (the files beside the saves; none where the cache has none)."""
    import json

    from benchsuite.config import cache_dir

    try:
        folder = cache_dir() / "runs"
    except OSError:
        return []
    out = []
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict) and isinstance(doc.get("about"), dict) and path.with_suffix(".pkl").exists():
            out.append(doc)
    return out
