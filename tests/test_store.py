"""The results store: hash keys, atomic writes, corruption is detected and never used."""

import json
import os

import numpy as np
import pytest

from benchsuite.store import CorruptResult, ResultsStore, atomic_write_text, config_key, provenance


def _config(**over):
    cfg = {"kind": "stability", "case": {"name": "typical-section", "mach": 0.0, "structure": {"a": -0.2}},
           "solver": {"name": "theodorsen", "settings": {"time_order": 4}}, "scheme": "hlm2",
           "n_per_period": 40, "vstar": 0.1 + 0.2, "periods": 10.0}
    cfg.update(over)
    return cfg


def test_key_is_a_hash_of_the_configuration_only():
    a = _config()
    b = dict(reversed(list(_config().items())))          # same content, other order
    assert config_key(a) == config_key(b)
    assert len(config_key(a)) == 20
    assert config_key(_config(n_per_period=41)) != config_key(a)
    assert config_key(_config(vstar=0.3)) != config_key(a)   # 0.1 + 0.2 != 0.3: floats by repr
    assert config_key(_config(solver={"name": "theodorsen", "settings": {"time_order": 2}})) != config_key(a)


def test_roundtrip_with_arrays_and_layout(tmp_path):
    store = ResultsStore(tmp_path)
    cfg = _config()
    t, q = np.linspace(0, 1, 11), np.random.default_rng(0).normal(size=(11, 2))
    rec = store.save(cfg, {"status": "ok", "growth_rate": -0.1, "bad": float("nan")}, {"t": t, "q": q}, provenance())
    path = tmp_path / "typical-section" / "theodorsen" / "stability" / f"{config_key(cfg)}.json"
    assert rec.path == path and path.exists() and path.with_suffix(".npz").exists()
    back = store.load(cfg)
    assert back.result["growth_rate"] == -0.1 and back.result["bad"] is None
    np.testing.assert_array_equal(back.arrays()["q"], q)
    assert back.meta["version"] and "commit" in back.meta and back.meta["cores"] >= 1
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]
    assert store.load(_config(n_per_period=7)) is None


@pytest.mark.parametrize("damage", ["truncate", "garbage", "edit-config", "npz-altered", "npz-missing", "no-result"])
def test_damaged_records_are_corrupt(tmp_path, damage):
    store = ResultsStore(tmp_path)
    cfg = _config()
    rec = store.save(cfg, {"status": "ok"}, {"t": np.arange(5.0)})
    path, npz = rec.path, rec.path.with_suffix(".npz")
    text = path.read_text()
    if damage == "truncate":
        path.write_text(text[: len(text) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00\xff" * 10)
    elif damage == "edit-config":
        doc = json.loads(text)
        doc["config"]["n_per_period"] = 41
        path.write_text(json.dumps(doc))
    elif damage == "npz-altered":
        npz.write_bytes(npz.read_bytes()[:-7])
    elif damage == "npz-missing":
        npz.unlink()
    else:
        doc = json.loads(text)
        del doc["result"]
        path.write_text(json.dumps(doc))
    with pytest.raises(CorruptResult) as exc:
        store.load(cfg)
    assert str(path) in str(exc.value)


def test_interrupted_write_leaves_nothing(tmp_path, monkeypatch):
    target = tmp_path / "d" / "x.json"

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_text(target, "{}")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_manifest_roundtrip(tmp_path):
    store = ResultsStore(tmp_path)
    assert store.load_manifest("c", "s") is None
    store.save_manifest("c", "s", {"plan": {"x": 1}})
    assert store.load_manifest("c", "s")["plan"] == {"x": 1}
    store.manifest_path("c", "s").write_text("{")
    with pytest.raises(CorruptResult):
        store.load_manifest("c", "s")


def test_a_setting_added_after_stored_units_keeps_their_keys_at_its_default():
    """``Setting(keyed_at_default=False)``: at its default the setting is left out of the stored
    configuration (so the key of a unit stored before it existed is unchanged); set to anything else,
    it is in, and the key changes."""
    from benchsuite.api import Setting, stored_settings
    from benchsuite.store import config_key

    before = {"cfl": Setting(3.5)}
    after = {**before, "multigrid": Setting(1, keyed_at_default=False), "mesh": Setting("coarse")}
    old = {"cfl": 3.5, "mesh": "coarse"}
    assert stored_settings(after, {**old, "multigrid": 1}) == old
    assert config_key({"settings": stored_settings(after, {**old, "multigrid": 1})}) == config_key({"settings": old})
    assert stored_settings(after, {**old, "multigrid": 3}) == {**old, "multigrid": 3}
    assert stored_settings(before, {"cfl": 3.5}) == {"cfl": 3.5}  # keyed settings stay at their default


def test_the_commit_is_dirty_for_code_changes_not_for_generated_reports(tmp_path):
    """A sweep writes its manifest under ``reports/`` as it starts: that must not mark the runs it
    then computes ``+dirty``; a changed tracked file elsewhere (code, a case) must."""
    import shutil
    import subprocess

    from benchsuite.provenance import git_commit

    if shutil.which("git") is None:
        pytest.skip("no git on this machine")
    repo = tmp_path / "repo"
    (repo / "reports" / "c").mkdir(parents=True)
    (repo / "pkg").mkdir()
    (repo / "reports" / "c" / "sweep.json").write_text("{}")
    (repo / "pkg" / "code.py").write_text("x = 1\n")

    def git(*args):
        subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                       env={**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                            "GIT_COMMITTER_EMAIL": "t@t"})

    git("init", "-q")
    git("add", ".")
    git("commit", "-q", "-m", "one")
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    (repo / "reports" / "c" / "sweep.json").write_text('{"schemes": ["hlm4"]}')
    assert git_commit(str(repo / "pkg")) == head
    git_commit.cache_clear()
    (repo / "pkg" / "code.py").write_text("x = 2\n")
    assert git_commit(str(repo / "pkg")) == head + "+dirty"
    git_commit.cache_clear()


def test_records_name_the_commit_the_process_imported_not_a_later_one(tmp_path):
    """A sweep that runs for hours while commits land saves its first record after them: the commit
    it names is the one its code was imported at (taken at import, not at the first save)."""
    import subprocess
    import sys

    script = "import benchsuite.store, benchsuite.provenance as p; print(p.git_commit.cache_info().currsize)"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["1"]      # computed (and kept) as the module was imported


def test_a_claim_is_held_until_released_or_its_holder_dies(tmp_path):
    """Sweeps sharing a store claim a unit before computing it: a second claim is refused while the
    first is held (also within one process), the holder is named, and a process killed holding a
    claim frees it (the kernel drops its lock: nothing stale to clean up)."""
    import subprocess
    import sys

    store, cfg = ResultsStore(tmp_path), _config()
    mine = store.claim(cfg)
    assert mine is not None and store.claim(cfg) is None
    assert store.claim_holder(cfg)["pid"] == os.getpid()
    assert store.claim(_config(n_per_period=41)) is not None          # another unit: free
    mine.release()
    assert store.claim_holder(cfg) is None and not store.claim_path(cfg).exists()
    again = store.claim(cfg)
    assert again is not None
    again.release()

    code = ("import json, os, sys\nfrom benchsuite.store import ResultsStore\n"
            "c = ResultsStore(sys.argv[1]).claim(json.loads(sys.argv[2]))\n"
            "print(c is not None, flush=True)\nsys.stdin.readline()\nos._exit(9)\n")
    child = subprocess.Popen([sys.executable, "-c", code, str(tmp_path), json.dumps(cfg)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "True"
        assert store.claim(cfg) is None and store.claim_holder(cfg)["pid"] == child.pid
    finally:
        child.stdin.write("\n")
        child.stdin.close()
        child.wait(timeout=60)
    assert child.returncode == 9 and store.claim_path(cfg).exists()      # died without releasing
    assert store.claim_holder(cfg) is None
    taken = store.claim(cfg)
    assert taken is not None
    taken.release()


def test_a_filesystem_without_locks_is_said_and_claims_nothing(tmp_path, monkeypatch):
    """flock failing for want of locks (ENOLCK on NFS without its lock daemon), not because a unit is
    held: a warning, and claims that hold nothing (no sweep waits forever on a unit no one holds)."""
    import errno

    from benchsuite import store as store_module

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(store_module.fcntl, "flock", no_locks)
    monkeypatch.setattr(store_module, "_NO_LOCKS", [])
    store, cfg = ResultsStore(tmp_path), _config()
    with pytest.warns(UserWarning, match="no advisory locks"):
        first = store.claim(cfg)
    second = store.claim(cfg)
    assert first is not None and second is not None and first.fd is None
    assert store.claim_holder(cfg) is None


def test_a_search_run_stopped_part_way_goes_on_from_its_save(tmp_path, monkeypatch):
    """A flutter search's run (through the store's run cache, as a sweep's worker runs it) stopped at
    step 50 leaves its save in the cache; the same run asked again goes on from it (not from step 0)
    and stores the summary of the uninterrupted run; the save is gone once the run is stored."""
    from benchsuite.flutter import run_summary
    from benchsuite.simulate import simulate
    from benchsuite.store import stored_runs

    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("BENCHSUITE_CHECKPOINT_S", "0")                 # a save after every step
    args = dict(vstar=0.45, n_per_period=40, periods=3)
    whole = simulate("typical-section", "theodorsen", "hlm4", **args)
    store = ResultsStore(tmp_path / "res")
    cache = stored_runs(store, {"case": {"name": "typical-section"}, "solver": {"name": "theodorsen"}, "scheme": "hlm4",
                                "n_per_period": 40, "periods": 3})
    parts = []

    def compute(checkpoint=None, stop=None):
        def halt(k, total, e, counters):
            if k == stop:
                raise KeyboardInterrupt
        r = simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=checkpoint, on_step=halt)
        parts.append(r.extra.get("resumed_at_step", 0))
        return dict(run_summary(r, 0.0), period=r.period)

    with pytest.raises(KeyboardInterrupt):
        cache(0.45, lambda checkpoint=None: compute(checkpoint, stop=50))
    assert len(list((tmp_path / "cache" / "runs").glob("flutter-run-*.pkl"))) == 1
    got = cache(0.45, compute)
    assert parts == [49]
    assert got["growth_rate"] == run_summary(whole, 0.0)["growth_rate"] and got["steps"] == 120
    assert not list((tmp_path / "cache" / "runs").glob("*.pkl"))


def test_a_run_saved_part_way_counts_as_its_search_s_done_work_in_the_plan(tmp_path, monkeypatch):
    """A search's run stopped after its save at step 60 leaves, beside the save, what it is and how far
    it got; the plan's costs count its fluid solves as its search's work done (so a piece that
    resumes it is planned at what is left), and nothing once the run is stored."""
    from benchsuite.flutter import run_summary
    from benchsuite.resume import saved_progress
    from benchsuite.simulate import simulate
    from benchsuite.store import search_key, stored_runs
    from benchsuite.sweep.estimate import stored_costs

    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("BENCHSUITE_CHECKPOINT_S", "0")
    base = {"case": {"name": "typical-section"}, "solver": {"name": "theodorsen", "settings": {}}, "scheme": "hlm4",
            "n_per_period": 40, "periods": 3}
    store = ResultsStore(tmp_path / "res")
    cache = stored_runs(store, base)
    solves = {}

    def compute(checkpoint=None, stop=None):
        def halt(k, total, e, counters):
            solves[k] = counters.fluid_solves
            if k == stop:
                raise KeyboardInterrupt
        r = simulate("typical-section", "theodorsen", "hlm4", vstar=0.45, n_per_period=40, periods=3,
                     checkpoint=checkpoint, on_step=halt)
        return dict(run_summary(r, 0.0), period=r.period)

    with pytest.raises(KeyboardInterrupt):
        cache(0.45, lambda checkpoint=None: compute(checkpoint, stop=61))
    (doc,) = saved_progress()
    assert (doc["step"], doc["steps"], doc["about"]["vstar"]) == (60, 120, 0.45)
    costs = stored_costs(store, "typical-section", "theodorsen", {}, saved_progress())
    assert 60 <= doc["fluid_solves"] <= solves[60]              # a solve a step, and the start's
    assert costs.done[search_key(base)] == doc["fluid_solves"]
    cache(0.45, compute)
    assert saved_progress() == [] and not list((tmp_path / "cache" / "runs").glob("*"))


def test_a_search_run_killed_after_its_end_but_before_it_was_stored_is_not_run_again(tmp_path, monkeypatch):
    """A run that completed but whose record could not be stored (here the store's ``save`` fails, as
    a kill in that window would leave it) keeps its result in the cache; the run asked again takes it
    from there without a step, and stores it; then the cache holds nothing."""
    from benchsuite.flutter import run_summary
    from benchsuite.simulate import simulate
    from benchsuite.store import stored_runs

    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path / "cache"))
    args = dict(vstar=0.45, n_per_period=40, periods=3)
    store = ResultsStore(tmp_path / "res")
    cache = stored_runs(store, {"case": {"name": "typical-section"}, "solver": {"name": "theodorsen"}, "scheme": "hlm4",
                                "n_per_period": 40, "periods": 3})
    steps = []

    def compute(checkpoint=None):
        r = simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=checkpoint,
                     on_step=lambda k, *a: steps.append(k))
        return dict(run_summary(r, 0.0), period=r.period)

    save = store.save

    def killed(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(store, "save", killed)
    with pytest.raises(KeyboardInterrupt):
        cache(0.45, compute)
    ran = len(steps)
    assert ran > 0 and len(list((tmp_path / "cache" / "runs").glob("flutter-run-*.pkl"))) == 1
    monkeypatch.setattr(store, "save", save)
    got = cache(0.45, compute)
    assert len(steps) == ran                                   # not one step more
    assert got["steps"] == 120 and store.load({"case": {"name": "typical-section"}, "solver": {"name": "theodorsen"},
                                               "scheme": "hlm4", "n_per_period": 40, "periods": 3,
                                               "kind": "flutter-run", "vstar": 0.45}) is not None
    assert not list((tmp_path / "cache" / "runs").glob("*.pkl"))
