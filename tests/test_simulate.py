import numpy as np
import pytest

from benchsuite.api import BenchsuiteError
from benchsuite.simulate import make_solver, resolve_case, simulate, time_step


def test_response_shapes_and_counters():
    r = simulate("typical-section", "theodorsen", "hlm4", vstar=0.4, n_per_period=50, periods=2)
    assert r.status == "ok"
    assert r.q.shape == (101, 2) and r.qdot.shape == (101, 2) and r.F.shape == (101, 2)
    np.testing.assert_allclose(np.diff(r.t), r.dt)
    assert r.fluid_solves >= 100 and r.wall_time_s > 0
    df = r.to_frame()
    assert list(df.columns[:3]) == ["t", "h/b", "alpha"]


def test_dt_is_flutter_period_over_n():
    c = resolve_case("typical-section")
    flow = make_solver(c)
    _, wf = flow.reference_flutter(c, c.mach)
    assert time_step(c, flow, 100) == pytest.approx(2 * np.pi / wf / 100)


def test_case_flutter_frequency_overrides_reference():
    import dataclasses

    c = dataclasses.replace(resolve_case("typical-section"), flutter_frequency=0.5)
    assert time_step(c, make_solver(c), 10) == pytest.approx(2 * np.pi / 0.5 / 10)


def test_unstable_scheme_stops_early_as_diverged():
    # ealm4 is numerically unstable at N = 12 on this case (its stability region is small)
    r = simulate("typical-section", "theodorsen", "ealm4", vstar=0.4, n_per_period=12, periods=20)
    assert r.status == "diverged"
    assert len(r.t) < 12 * 20 + 1
    assert "initial" in r.reason or "non-finite" in r.reason


def test_flutter_above_critical_speed_grows():
    c = resolve_case("typical-section")
    vf, _ = make_solver(c).reference_flutter(c, c.mach)
    below = simulate(c, None, "hlm4", vstar=0.95 * vf, n_per_period=100, periods=10).identify()
    above = simulate(c, None, "hlm4", vstar=1.05 * vf, n_per_period=100, periods=10).identify()
    assert below.growth_rate < 0 < above.growth_rate


@pytest.mark.parametrize("kw", [dict(vstar=-1.0), dict(periods=0.0), dict(n_per_period=2)])
def test_bad_run_parameters(kw):
    args = dict(vstar=0.4, n_per_period=50, periods=1) | kw
    with pytest.raises(BenchsuiteError):
        simulate("typical-section", "theodorsen", "hlm4", **args)


def test_flow_failure_is_a_diverged_result():
    from benchsuite_plugins.flow.theodorsen import Theodorsen

    class Breaks(Theodorsen):
        name = "breaks"

        def advance(self, q, qdot):
            if self.nsteps >= 30:
                raise BenchsuiteError("negative pressure in cell 17")
            return super().advance(q, qdot)

    c = resolve_case("typical-section")
    f = Breaks()
    f.prepare(c, 0.0)
    r = simulate(c, f, "hlm2", vstar=0.4, n_per_period=20, periods=5)
    assert r.status == "diverged" and "negative pressure" in r.reason
    assert len(r.t) == 31  # levels 0..30 stored, the failing step not


def test_case_reference_table_fixes_dt_for_its_solver(tmp_path):
    from benchsuite_plugins.cases.toml_cases import case_dir, load_case

    text = (case_dir() / "typical-section.toml").read_text()
    f = tmp_path / "ref.toml"
    f.write_text(text + '\n[reference.theodorsen]\nflutter_speed_index = 0.5\nflutter_frequency = 0.25\nsource = "test"\n')
    c = load_case(f)
    from benchsuite.simulate import reference_flutter

    flow = make_solver(c, "theodorsen")
    assert reference_flutter(c, flow) == (0.5, 0.25, "test")
    assert time_step(c, flow, 10) == pytest.approx(2 * np.pi / 0.25 / 10)


def test_case_published_table_is_checked_and_kept_out_of_unit_keys(tmp_path):
    from benchsuite.store import config_key
    from benchsuite.sweep import make_plan, stability_config
    from benchsuite_plugins.cases.toml_cases import CaseFileError, case_dir, load_case

    text = (case_dir() / "typical-section.toml").read_text()
    f = tmp_path / "pub.toml"
    f.write_text(text + '\n[published]\nsource = "a paper"\n[published.stability_limits]\nhlm2 = "N > 30"\n')
    c = load_case(f)
    assert c.published == {"source": "a paper", "stability_limits": {"hlm2": "N > 30"}}
    plain = make_plan(resolve_case("typical-section"), "theodorsen", ["hlm2"], [40])
    plan = make_plan(c, "theodorsen", ["hlm2"], [40])
    assert plan["published"] == c.published and plain["published"] == {}
    # printed beside the results, never part of what identifies a stored run
    assert config_key(stability_config(plan, "hlm2", 40, 0.5)) == config_key(stability_config(plain, "hlm2", 40, 0.5))
    for bad in ('\n[published]\nlimits = 3\n', '\n[published.stability_limits]\nhlm2 = 30\n'):
        f.write_text(text + bad)
        with pytest.raises(CaseFileError, match="published"):
            load_case(f)


def test_no_reference_is_a_clear_error(monkeypatch):
    from benchsuite_plugins.flow.theodorsen import Theodorsen

    monkeypatch.setattr(Theodorsen, "reference_flutter", lambda self, case, mach: None)
    c = resolve_case("typical-section")
    with pytest.raises(BenchsuiteError, match=r"\[reference.theodorsen\]"):
        time_step(c, make_solver(c, "theodorsen"), 10)


def test_step_notes_say_the_pace_and_the_time_left(caplog):
    """A run's progress notes, on a fake clock: steps 100 to 1000 (the first call, at step 100, sets
    the pace's origin) of 2 s and 30 pseudo-iterations each, after 1,000 pseudo-iterations before it,
    noted at most every 120 s; at step 400 of 1000, 600 s after step 100: 2 s a step, 600 steps left,
    so 20 min left."""
    import logging
    from types import SimpleNamespace

    from benchsuite.progress import step_notes

    now = {"t": 0.0}
    counters = SimpleNamespace(pseudo_iterations=0)
    on_step = step_notes("ca-rk N = 1040", every_s=120.0, clock=lambda: now["t"])
    logger = logging.getLogger("benchsuite.progress")
    records: list[logging.LogRecord] = []
    handler = logging.Handler(logging.INFO)
    handler.emit = records.append          # the logger's own handler: whatever else is configured
    logger.addHandler(handler)
    try:
        with caplog.at_level(logging.INFO, logger="benchsuite.progress"):
            for step in range(100, 1001, 10):
                now["t"], counters.pseudo_iterations = 2.0 * (step - 100), 30 * step + 1000
                on_step(step, 1000, None, counters)
    finally:
        logger.removeHandler(handler)
    lines = [r.getMessage() for r in records]
    assert len(lines) == 1800 // 120           # one note a 120 s of the 1800 s run after its first call
    assert "step 400/1000 (40 %)" in lines[4] and "30.0 pseudo-iterations a step" in lines[4]
    assert lines[4].endswith("10 min, about 20 min left")


@pytest.mark.parametrize("scheme", ["hlm4", "ia-rk", "ialm2"])
def test_a_run_stopped_part_way_resumes_from_its_checkpoint_bit_for_bit(tmp_path, scheme):
    """A run stopped after its save at step 60 (here by an exception from ``on_step``, as a kill
    would leave the file), then started again with the same checkpoint, gives the uninterrupted
    run's histories bit for bit and the whole run's work; the file goes when the run ends.  A
    checkpoint of another key is not resumed."""
    from benchsuite.resume import RunCheckpoint

    args = dict(vstar=0.45, n_per_period=40, periods=3)
    whole = simulate("typical-section", "theodorsen", scheme, **args)

    class Stop(Exception):
        pass

    def stop_at_70(k, total, e, counters):
        if k >= 70:
            raise Stop

    path = tmp_path / "run.pkl"
    with pytest.raises(Stop):
        simulate("typical-section", "theodorsen", scheme, **args, on_step=stop_at_70,
                 checkpoint=RunCheckpoint(path, "run-a", every_steps=60))
    assert path.exists()
    assert RunCheckpoint(path, "run-b").load() is None               # another run's key: not this run's state
    part = simulate("typical-section", "theodorsen", scheme, **args, checkpoint=RunCheckpoint(path, "run-a", every_steps=60))
    assert part.extra["resumed_at_step"] == 60 and not path.exists()
    np.testing.assert_array_equal(part.q, whole.q)
    np.testing.assert_array_equal(part.F, whole.F)
    assert part.fluid_solves == whole.fluid_solves


@pytest.mark.parametrize("vstar, status", [(0.45, "ok"), (0.9, "diverged")])
def test_a_holding_checkpoint_keeps_the_result_until_the_caller_has_stored_it(tmp_path, monkeypatch, vstar, status):
    """A holding checkpoint's run leaves, at its end, a small record of its result (no flow state)
    that the same run, called again as after a kill before its result was stored, returns without a
    step: the same histories, status, reason and work.  A completed run (V* 0.45, below the typical
    section's flutter speed) and a diverged one (V* 0.9, twice it, with a low divergence factor)
    alike; a temporary file of a killed save goes at a later save once an hour old (a younger one may
    be another process's save in progress); ``until_stored`` removes the file when its body returns,
    keeps it when the body raises, and with ``fresh`` drops an earlier save first."""
    import os
    import time

    from benchsuite.resume import RunCheckpoint, until_stored

    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path / "cache"))
    args = dict(vstar=vstar, n_per_period=40, periods=6, divergence_factor=3.0)
    whole = simulate("typical-section", "theodorsen", "hlm4", **args)
    assert whole.status == status and whole.startup_fluid_solves > 0
    path = tmp_path / "run.pkl"
    stale, young = tmp_path / ".run.pkl.x1y2.tmp", tmp_path / ".run.pkl.z3w4.tmp"
    stale.write_bytes(b"a save cut short")
    young.write_bytes(b"a save in progress")
    os.utime(stale, (time.time() - 7200, time.time() - 7200))
    ck = RunCheckpoint(path, "a", every_steps=50)
    ck.hold = True
    first = simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=ck)
    assert path.exists() and not stale.exists() and young.exists() and path.stat().st_size < 50_000
    kept = path.read_bytes()
    held = RunCheckpoint(path, "a")
    held.hold = True
    assert simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=held).startup_fluid_solves == \
        whole.startup_fluid_solves
    assert path.read_bytes() == kept                              # a held result is not saved over
    calls = []
    again = simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=RunCheckpoint(path, "a"),
                     on_step=lambda *a: calls.append(a))
    assert calls == []                                           # no step was taken
    assert (again.status, again.reason) == (first.status, whole.reason)
    assert again.extra["resumed_at_step"] == len(whole.t) - 1
    np.testing.assert_array_equal(again.q, whole.q)
    np.testing.assert_array_equal(again.F, whole.F)
    assert (again.fluid_solves, again.pseudo_iterations, again.startup_fluid_solves) == \
        (whole.fluid_solves, whole.pseudo_iterations, whole.startup_fluid_solves)
    assert not path.exists()                                     # a plain checkpoint clears at the run's end

    with pytest.raises(RuntimeError):
        with until_stored("run", {"v": vstar}) as held:
            simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=held)
            raise RuntimeError("killed before the result was stored")
    assert held.path.exists()
    with until_stored("run", {"v": vstar}, fresh=True) as held:
        assert not held.path.exists()                            # --force: the run starts over
        simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=held)
        assert held.path.exists()
    assert not held.path.exists()


def test_a_run_whose_cache_cannot_be_written_goes_on_unsaved_and_a_save_of_another_layout_is_dropped(tmp_path, caplog):
    """A cache that cannot be written (here its folder is a file) turns saving off with a warning and
    the run completes as without; a save of another layout (a scheme whose state differs, as after a
    change of code) is not applied: the run starts over and gives the uninterrupted result."""
    import logging

    from benchsuite.resume import RunCheckpoint

    args = dict(vstar=0.45, n_per_period=40, periods=2)
    whole = simulate("typical-section", "theodorsen", "hlm4", **args)
    (tmp_path / "file").write_text("not a folder")
    with caplog.at_level(logging.WARNING, logger="benchsuite.resume"):
        r = simulate("typical-section", "theodorsen", "hlm4", **args,
                     checkpoint=RunCheckpoint(tmp_path / "file" / "run.pkl", "a", every_steps=10))
    np.testing.assert_array_equal(r.q, whole.q)
    assert any("checkpoints off" in m.getMessage() for m in caplog.records)

    class Stop(Exception):
        pass

    def stop(k, total, e, counters):
        if k == 30:
            raise Stop

    path = tmp_path / "run.pkl"
    with pytest.raises(Stop):
        simulate("typical-section", "theodorsen", "ia-rk", **args, on_step=stop,
                 checkpoint=RunCheckpoint(path, "b", every_steps=20))
    again = simulate("typical-section", "theodorsen", "hlm4", **args, checkpoint=RunCheckpoint(path, "b", every_steps=20))
    assert "resumed_at_step" not in again.extra and not path.exists()
    np.testing.assert_array_equal(again.q, whole.q)
