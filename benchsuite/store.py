"""The results store: every unit of work kept with its full configuration, keyed by its hash.

Layout (after asv's ``results/<machine>/<commit>.json``, but keyed by what was computed rather than
by where, so that a result is found again whatever machine or commit asks)::

    results/
      <case>/<solver>/
        sweep.json                   the latest sweep's parameters (what `benchsuite report` rebuilds)
        flutter/<key>.json           one flutter search: a scheme at one N
        flutter/<key>.npz            its first run's time history (at the starting V*)
        stability/<key>.json         one short run: a scheme at one N and one V*
        stability/<key>.npz          its time history
        <kind>/<key>.claim           while a sweep computes the unit: its claim (not a result)

``<key>`` is the first 20 hex digits of the SHA-256 of the unit's configuration as canonical JSON
(sorted keys, no whitespace, floats by ``repr``): case (structure, Mach, perturbation, ...), flow
solver and all its settings, scheme, N, V* or the search's parameters, periods.  The package
version, the git commit, the date and the machine are *metadata* kept beside it, not part of the
key: a new commit reuses what an old one computed (``--force`` recomputes).

Writes are atomic: the arrays and then the record are written to a temporary file in the same
directory and moved into place with :func:`os.replace`; the record is written last and names the
SHA-256 of its array file, so a record is complete or absent.  A record that does not parse, whose
key does not match its configuration, or whose array file is missing or altered is *corrupt*: it
is reported and recomputed, never used.

Claims let several sweeps share one store (processes on one machine, or on machines that share the
disk): a sweep takes a unit's claim (an advisory ``flock`` on ``<key>.claim``) before it computes it,
and leaves a unit another sweep holds to that sweep.  The kernel drops a claim with the process that
held it, so a killed sweep leaves nothing stale behind.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import math
import os
import socket
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from benchsuite.provenance import cpu_model, git_commit, machine_info  # noqa: F401 - re-exported

SCHEMA = 1
KEY_DIGITS = 20


class CorruptResult(Exception):
    """A stored record that cannot be trusted (the message says why)."""


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no whitespace; non-finite floats are an error (they do not round-trip)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_plain)


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (tuple, set)):
        return list(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def config_key(config: dict) -> str:
    """The store key of a configuration: SHA-256 of its canonical JSON, first 20 hex digits."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()[:KEY_DIGITS]


def search_key(config: dict) -> str:
    """A flutter search's configuration as each of its stored runs (kind ``flutter-run``) carries it:
    the search's, less ``kind`` and ``vstar`` (the runs' speeds)."""
    return canonical_json({k: v for k, v in config.items() if k not in ("kind", "vstar")})


def json_safe(obj: Any) -> Any:
    """``obj`` with non-finite floats replaced by ``None`` and numpy scalars by Python ones."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# -- provenance ----------------------------------------------------------------------------------
def provenance() -> dict:
    from benchsuite import __version__

    piece = os.environ.get("BENCHSUITE_PIECE")      # the sweep call computing it (benchsuite.sweep.pieces)
    return {"version": __version__, "commit": git_commit(), "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            **machine_info(), **({"piece": piece} if piece else {})}


# -- atomic files ------------------------------------------------------------------------------------
def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _umask()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory and :func:`os.replace`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)                 # mkstemp makes 0600; a result is an ordinary file
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


# -- claims --------------------------------------------------------------------------------------------
try:
    import fcntl
except ImportError:                          # no advisory locks (Windows): every claim succeeds
    fcntl = None


@dataclass
class Claim:
    """A unit's claim, held (an exclusive ``flock``) until :meth:`release` or the process ends."""

    path: Path
    fd: int | None

    def release(self) -> None:
        """Drop the claim: the file goes first, so that no one locks a name about to vanish."""
        if self.fd is None:
            return
        try:
            self.path.unlink()
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None


_HELD = {errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES}
_NO_LOCKS: list[str] = []                    # the first error of a filesystem that has no flock


def _take_claim(path: Path, holder: dict) -> Claim | None:
    if fcntl is None or _NO_LOCKS:
        return Claim(path, None)
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(8):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_UMASK)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in _HELD:           # another open file holds it: a live sweep
                return None
            _NO_LOCKS.append(f"{path.parent}: {exc.strerror or exc}")   # ENOLCK, ENOTSUP, ...: no claims here
            import warnings

            warnings.warn(f"the results store's filesystem has no advisory locks ({_NO_LOCKS[0]}): sweeps on it "
                          "do not claim units, so two sweeps started on it may compute the same unit", stacklevel=3)
            return Claim(path, None)
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if not same:                         # its holder released it (and unlinked it) as we opened it
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(holder).encode())
        return Claim(path, fd)
    return None


# -- records --------------------------------------------------------------------------------------
@dataclass
class Record:
    """One stored unit: its configuration, what it computed, where and when, and its arrays."""

    key: str
    kind: str
    config: dict
    result: dict
    meta: dict = field(default_factory=dict)
    path: Path | None = None
    _arrays_path: Path | None = None
    _arrays: dict | None = None

    @property
    def status(self) -> str:
        return str(self.result.get("status", ""))

    def arrays(self) -> dict[str, np.ndarray]:
        """The time history (``t``, ``q``, ...); empty if the unit stored none."""
        if self._arrays is None:
            if self._arrays_path is None:
                self._arrays = {}
            else:
                with np.load(self._arrays_path, allow_pickle=False) as z:
                    self._arrays = {k: z[k] for k in z.files}
        return self._arrays


class ResultsStore:
    """Hash-keyed, atomic, resumable storage of units under ``root/<case>/<solver>/<kind>/``."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    # -- paths ---------------------------------------------------------------------------------------
    def directory(self, case: str, solver: str) -> Path:
        return self.root / case / solver

    def record_path(self, config: dict) -> Path:
        return self.directory(config["case"]["name"], config["solver"]["name"]) / config["kind"] / f"{config_key(config)}.json"

    def claim_path(self, config: dict) -> Path:
        return self.record_path(config).with_suffix(".claim")

    # -- claims --------------------------------------------------------------------------------------
    def claim(self, config: dict) -> Claim | None:
        """Take the unit's claim, or ``None`` where another sweep (process or open claim) holds it."""
        holder = {"host": socket.gethostname(), "pid": os.getpid(), "since": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        return _take_claim(self.claim_path(config), holder)

    def claim_holder(self, config: dict) -> dict | None:
        """Who holds the unit's claim (host, pid, since), or ``None`` where no live sweep holds it."""
        path = self.claim_path(config)
        if fcntl is None or _NO_LOCKS or not path.exists():
            return None
        try:
            probe = _take_claim(path, {})
        except OSError:                      # a store it cannot open for writing (read-only): no sweep there
            return None
        if probe is not None:                # no one held it: a leftover file
            probe.release()
            return None
        try:
            return json.loads(path.read_text() or "{}")
        except (OSError, json.JSONDecodeError):
            return {}

    # -- read ----------------------------------------------------------------------------------------
    def load(self, config: dict) -> Record | None:
        """The stored record of ``config``; ``None`` if absent; :class:`CorruptResult` if it cannot be trusted."""
        path = self.record_path(config)
        if not path.exists():
            return None
        return self.read(path, expect_key=config_key(config))

    def read(self, path: Path, expect_key: str | None = None) -> Record:
        try:
            doc = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CorruptResult(f"{path}: not a readable JSON record ({exc})") from None
        if not isinstance(doc, dict) or any(k not in doc for k in ("schema", "key", "kind", "config", "result")):
            raise CorruptResult(f"{path}: incomplete record (missing schema/key/kind/config/result)")
        if doc["schema"] != SCHEMA:
            raise CorruptResult(f"{path}: record schema {doc['schema']!r}, this version reads {SCHEMA}")
        try:
            actual = config_key(doc["config"])
        except (TypeError, ValueError) as exc:
            raise CorruptResult(f"{path}: configuration does not serialise ({exc})") from None
        if doc["key"] != actual or path.stem != actual or (expect_key is not None and actual != expect_key):
            raise CorruptResult(f"{path}: key does not match the configuration it holds")
        arrays_path = None
        if doc.get("arrays"):
            arrays_path = path.with_name(doc["arrays"]["file"])
            try:
                digest = hashlib.sha256(arrays_path.read_bytes()).hexdigest()
            except OSError:
                raise CorruptResult(f"{path}: its time history {arrays_path.name} is missing") from None
            if digest != doc["arrays"]["sha256"]:
                raise CorruptResult(f"{path}: its time history {arrays_path.name} is altered or truncated")
        return Record(key=actual, kind=doc["kind"], config=doc["config"], result=doc["result"],
                      meta=doc.get("meta", {}), path=path, _arrays_path=arrays_path)

    # -- write ---------------------------------------------------------------------------------------
    def save(self, config: dict, result: dict, arrays: dict[str, np.ndarray] | None = None,
             meta: dict | None = None) -> Record:
        """Store one unit atomically: arrays first (``.npz``), then the record that names their hash."""
        key = config_key(config)
        path = self.record_path(config)
        doc: dict[str, Any] = {"schema": SCHEMA, "key": key, "kind": config["kind"], "config": config,
                               "result": json_safe(result), "meta": json_safe(meta or {})}
        if arrays:
            buf = io.BytesIO()
            np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
            data = buf.getvalue()
            npz = path.with_suffix(".npz")
            atomic_write_bytes(npz, data)
            doc["arrays"] = {"file": npz.name, "sha256": hashlib.sha256(data).hexdigest()}
        atomic_write_text(path, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False))
        return Record(key=key, kind=config["kind"], config=config, result=doc["result"], meta=doc["meta"],
                      path=path, _arrays_path=path.with_suffix(".npz") if arrays else None)

    # -- sweep manifests -------------------------------------------------------------------------------
    def search_runs(self, case: str, solver: str) -> dict[str, list[dict]]:
        """Every readable stored run of a flutter search under ``case``/``solver`` (kind ``flutter-run``),
        by its search's :func:`search_key`, in order of speed: what a search that has not finished
        (or whose record is not stored yet) has done so far."""
        out: dict[str, list[dict]] = {}
        folder = self.directory(case, solver) / "flutter-run"
        for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
            try:
                doc = json.loads(path.read_text())
                key = search_key(doc["config"])
            except (OSError, ValueError, TypeError, KeyError):
                continue
            if isinstance(doc.get("result"), dict):
                out.setdefault(key, []).append(doc["result"])
        for runs in out.values():
            runs.sort(key=lambda r: r.get("vstar") or 0.0)
        return out

    def manifest_path(self, case: str, solver: str) -> Path:
        return self.directory(case, solver) / "sweep.json"

    def save_manifest(self, case: str, solver: str, manifest: dict) -> Path:
        path = self.manifest_path(case, solver)
        atomic_write_text(path, json.dumps(json_safe(manifest), indent=1, sort_keys=True))
        return path

    def load_manifest(self, case: str, solver: str) -> dict | None:
        path = self.manifest_path(case, solver)
        if not path.exists():
            return None
        try:
            doc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise CorruptResult(f"{path}: not a readable sweep manifest ({exc})") from None
        if not isinstance(doc, dict) or "plan" not in doc:
            raise CorruptResult(f"{path}: not a sweep manifest (no 'plan')")
        return doc


# -- a search's runs in a store ------------------------------------------------------------------------
def stored_runs(store, base: dict, history: Callable[[Any], dict] | None = None
                ) -> Callable[[float, Callable[[], dict]], dict]:
    """A flutter search's ``run_cache`` (:func:`benchsuite.flutter.flutter_search`) in ``store`` (a
    :class:`ResultsStore`): each run a record of kind ``flutter-run`` keyed by ``base``
    (what the run depends on: case, solver and settings, scheme, N, run length) and the run's ``vstar``,
    loaded where stored (a record that cannot be trusted is computed again), else computed and stored
    with its provenance.  ``history(response) -> arrays`` keeps the run's time history beside it (and
    its ``dof_names`` and ``dt`` in the record); without it only the summary is kept."""
    from benchsuite.resume import until_stored

    def cache(v: float, compute: Callable[[], dict]) -> dict:
        cfg = {**base, "kind": "flutter-run", "vstar": float(v)}
        try:
            rec = store.load(cfg)
        except CorruptResult:
            rec = None
        if rec is not None:
            return dict(rec.result)
        with until_stored("flutter-run", cfg) as checkpoint:   # a run stopped part way goes on from its save
            out = dict(compute(checkpoint))
            resp = out.pop("_response", None)
            arrays = None
            if history is not None and resp is not None:
                out.update(dof_names=list(resp.dof_names), dt=resp.dt)
                arrays = history(resp)
            store.save(cfg, out, arrays, meta=provenance())
        return out

    return cache
