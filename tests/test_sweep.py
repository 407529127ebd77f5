"""N sweeps: planning, the flutter search, the stability scan, reuse, resumption, failures, executors."""

import json
import math
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchsuite.api import BenchsuiteError
from benchsuite.cli import main
from benchsuite.executors import ProcessExecutor, SerialExecutor
from benchsuite.hookspecs import hookimpl
from benchsuite.plugins import Registry, default_registry, new_manager
from benchsuite.simulate import make_solver, resolve_case, time_step
from benchsuite.store import ResultsStore, config_key
from benchsuite.sweep import (StabilityScan, flutter_search, is_failed, make_plan, parse_n_list, run_sweep,
                              verdict)
from benchsuite_plugins.schemes.adams import HLM2
from helpers import stopping_at

CASE = "typical-section"
SMALL = dict(schemes=["hlm2", "ia-rk"], n_per_period=[20, 40], periods=6.0, stability={"periods": 4.0})


def small_plan(**over):
    kw = {**SMALL, **over}
    return make_plan(resolve_case(CASE), "theodorsen", kw.pop("schemes"), kw.pop("n_per_period"), **kw)


def plan_with(registry, **over):
    return small_plan(registry=registry, **over)


def table(outcome):
    """The convergence and stability results of a sweep, for comparisons between runs and executors."""
    an = outcome.analysis
    conv = {k: (rec.result["status"], rec.result["flutter_speed_index"]) for k, (cfg, rec) in an.flutter.items()}
    stab = {s: (ss.scan.limit, ss.scan.below, [(n, p) for n, _, p in ss.trail]) for s, ss in an.stability.items()}
    return conv, stab


# -- input ----------------------------------------------------------------------------------------
def test_n_list_parsing():
    assert parse_n_list("200, 40,40,75") == [40, 75, 200]
    assert parse_n_list(None) == [40, 75, 100, 200, 600, 1800, 3600]
    for bad in ("", ",", "40,x", "0", "-5"):
        with pytest.raises(BenchsuiteError):
            parse_n_list(bad)


def test_plan_rejects_bad_input():
    case = resolve_case(CASE)
    with pytest.raises(BenchsuiteError, match="unknown scheme 'nope'"):
        make_plan(case, "theodorsen", "hlm2,nope", "40")
    with pytest.raises(BenchsuiteError, match="below the minimum"):
        make_plan(case, "theodorsen", "hlm2", "2,40")
    with pytest.raises(BenchsuiteError, match="unknown table"):
        make_plan(case, "theodorsen", "hlm2", "40", tables="convergence,speed")
    with pytest.raises(BenchsuiteError, match="no setting"):
        make_plan(case, "theodorsen", "hlm2", "40", solver_settings={"nope": 1})


def test_search_start_moves_every_search_and_nothing_else(tmp_path):
    """``--search-start``: every flutter search starts there (its units' ``vstar_guess``), the root is
    the same to the search tolerance, and the errors are still taken from the case's reference."""
    with pytest.raises(BenchsuiteError, match="search-start"):
        small_plan(search_start=-1.0)
    store = ResultsStore(tmp_path)
    base = run_sweep(small_plan(schemes=["hlm2"], n_per_period=[40], tables="convergence"), store, SerialExecutor())
    v0 = base.analysis.vstar0
    moved = run_sweep(small_plan(schemes=["hlm2"], n_per_period=[40], tables="convergence", search_start=1.02 * v0),
                      store, SerialExecutor())
    (cfg0, rec0), = base.analysis.flutter.values()
    (cfg1, rec1), = moved.analysis.flutter.values()
    assert cfg0["vstar_guess"] == v0 and cfg1["vstar_guess"] == pytest.approx(1.02 * v0)
    assert moved.analysis.vstar0 == pytest.approx(1.02 * v0)
    assert rec1.result["runs"][0]["vstar"] == pytest.approx(1.02 * v0)
    assert rec1.result["flutter_speed_index"] == pytest.approx(rec0.result["flutter_speed_index"], rel=1e-6)
    assert moved.analysis.reference["vstar"] == base.analysis.reference["vstar"]


def test_plan_holds_the_full_configuration():
    plan = small_plan()
    assert plan["solver"]["settings"] == {"time_order": 4, "apparent_mass": "structure"}
    assert plan["qdot0"] == [0.0, 0.01] and plan["case"]["structure"]["mu"] == 20.0
    json.dumps(plan)                                        # plain data


# -- the flutter search ------------------------------------------------------------------------------
def test_flutter_search_agrees_with_find_flutter():
    from benchsuite.flutter import find_flutter

    case = resolve_case(CASE)
    flow = make_solver(case, "theodorsen")
    vf, _ = flow.reference_flutter(case, case.mach)
    ref = find_flutter(case, flow, "hlm2", 40, periods=6, vstar_guess=vf, xtol=1e-10)
    found, first = flutter_search(case, flow, default_registry().scheme("hlm2"), 40, 6.0, vf)
    res = found.as_dict()
    assert res["status"] == "ok"
    assert abs(res["flutter_speed_index"] / ref.flutter_speed_index - 1) < 1e-7
    assert first.vstar == vf and len(first.t) == 6 * 40 + 1
    assert res["n_runs"] <= len(ref.runs)


def test_flutter_search_reports_numerical_instability():
    """EALM4 at N = 10 on Isogai's case grows at every speed (a parasitic mode): no made-up number."""
    case = resolve_case("isogai-a")
    flow = make_solver(case, "theodorsen")
    vf, _ = flow.reference_flutter(case, case.mach)
    found, _ = flutter_search(case, flow, default_registry().scheme("ealm4"), 10, 6.0, vf)
    res = found.as_dict()
    assert res["status"] == "unstable" and res["flutter_speed_index"] is None
    assert all(r["search_growth_rate"] > 0 for r in res["runs"])
    # what the report says of it: the mode growing at the lowest speed turns outside the flutter band.
    # Isogai's in-vacuo frequencies by hand: det(K - lam M) = 0 with M = [[1, 1.8], [1.8, 3.48]],
    # K = diag(1, 3.48) gives sqrt(3.48) (1 - lam) = +-1.8 lam, lam = s / (s +- 1.8), s = sqrt(3.48)
    from benchsuite.report.rows import growing_mode
    from benchsuite.simulate import flutter_frequency
    from benchsuite.structure import structure_from_case

    s = math.sqrt(3.48)
    natural = tuple(structure_from_case(case).natural_frequencies())
    assert natural == pytest.approx((math.sqrt(s / (s + 1.8)), math.sqrt(s / (s - 1.8))), rel=1e-12)
    wf = flutter_frequency(case, flow)
    grows = growing_mode(res, 10, wf, natural)
    assert grows["kind"] == "grows at every V*" and grows["vstar"] == min(r["vstar"] for r in res["runs"])
    assert grows["parasitic"] and grows["frequency"] > 2.0 * wf and grows["nearest_mode"] == 2
    assert grows["highest_mode_samples"] == pytest.approx(10 * wf / natural[1])


def test_flutter_search_stops_refining_a_parasitic_root(monkeypatch):
    """Where the dominant mode switches at the root, the growth rate jumps there and each digit costs a
    bisection.  A root beyond which a mode outside the flutter band grows (a parasitic mode's zero, or
    a jump to one: the report calls the scheme unstable) is refined only to PARASITIC_XTOL; one beyond
    which the flutter mode grows, to xtol, whatever decays on the other side."""
    import types

    import numpy as np

    from benchsuite import flutter as flutter_module, search_runs
    from benchsuite import sweep

    root, omega = 0.4321, 1.0

    def fake_simulate(case, flow, scheme, vstar, **kw):
        return types.SimpleNamespace(vstar=vstar, status="ok", reason="", t=np.zeros(11), fluid_solves=10,
                                     startup_fluid_solves=0, pseudo_iterations=0, wall_time_s=0.0,
                                     fluid_wall_time_s=0.0, period=2 * np.pi, n_per_period=10)

    def runs_to_root(below, above):
        """``below``, ``above``: (growth rate, frequency) of the dominant mode on either side of the root."""
        monkeypatch.setattr(search_runs, "_identify", lambda resp: above if resp.vstar > root else below)
        found, _ = flutter_search(None, None, None, 10, 1.0, 0.8, omega_ref=omega)
        res = found.as_dict()
        assert res["status"] == "ok"
        return res

    monkeypatch.setattr(flutter_module, "simulate", fake_simulate)
    flutter = runs_to_root((-0.02, 0.98 * omega), (0.01, 0.98 * omega))
    # EALM4 on the Isogai case at N = 80 (its stored runs): the flutter mode decays below, a parasitic
    # mode at 26 omega_f grows above
    jump = runs_to_root((-0.0144, 0.755 * omega), (0.0039, 25.9 * omega))
    both = runs_to_root((-0.02, 3.0 * omega), (0.01, 3.0 * omega))
    # a slowly decaying parasitic mode below, the flutter mode growing above: the onset of flutter
    onset = runs_to_root((-0.001, 3.0 * omega), (0.01, 0.98 * omega))
    for res in (flutter, onset):
        assert not res["parasitic_stop"] and abs(res["flutter_speed_index"] - root) <= 1e-8 * 0.8 * 2
        assert sweep.root_status(res, omega) == "ok" and res["flutter_frequency"] == 0.98 * omega
    for res in (jump, both):
        assert res["parasitic_stop"] and abs(res["flutter_speed_index"] - root) <= sweep.PARASITIC_XTOL * 0.8
        assert sweep.root_status(res, omega) == "unstable"      # the frequency is the parasitic end's
    print(f"runs: flutter {flutter['n_runs']}, jump {jump['n_runs']}, parasitic both sides {both['n_runs']}")
    assert flutter["n_runs"] - max(jump["n_runs"], both["n_runs"]) >= 6       # of the four decades' bisections
    assert jump["parasitic_rule"] == {"band": list(sweep.PARASITIC_BAND), "xtol": sweep.PARASITIC_XTOL, "omega_ref": omega}
    # a stopped record stays unstable even were its frequency judged in band later (a wider band)
    assert sweep.root_status(dict(jump, growing_frequency=omega), omega) == "unstable"
    # records from before growing_frequency: the growing mode is found again from their runs
    old = {k: v for k, v in jump.items() if k not in ("growing_frequency", "parasitic_stop")}
    assert sweep.root_status(old, omega) == "unstable"
    old_onset = {k: v for k, v in onset.items() if k not in ("growing_frequency", "parasitic_stop")}
    assert sweep.root_status(dict(old_onset, flutter_frequency=3.0 * omega), omega) == "ok"


# -- the stability scan --------------------------------------------------------------------------------
def _scan(threshold, n_min=4, n_max=3600, passes=None):
    scan = StabilityScan(n_min, n_max, 1.5)
    passes = passes or (lambda n: n >= threshold)
    asked = []
    while (n := scan.next_n()) is not None:
        assert n not in asked
        asked.append(n)
        scan.feed(n, passes(n))
    return scan, asked


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=4, max_value=3600))
def test_scan_finds_any_monotone_threshold(threshold):
    scan, asked = _scan(threshold)
    assert scan.limit == threshold
    assert scan.below == (None if threshold == 4 else threshold - 1)
    assert len(asked) < 40


def test_scan_without_a_pass_and_with_a_lucky_pass():
    scan, _ = _scan(10**6)
    assert scan.limit is None and scan.below == 3600
    # a pass at 9 alone (its next grid point, 14, fails) is not taken for the limit
    scan, _ = _scan(0, passes=lambda n: n == 9 or n >= 30)
    assert scan.limit == 30 and scan.below == 29


def test_verdict_band():
    conv, s = (-0.1, 2.0), 0.1
    assert verdict({"status": "ok", "growth_rate": -0.1, "frequency": 2.0}, conv, s, 0.5, 1.0)[0]
    assert verdict({"status": "ok", "growth_rate": -0.19, "frequency": 2.0}, conv, s, 0.5, 1.0)[0]
    ok, why = verdict({"status": "ok", "growth_rate": -0.04, "frequency": 9.0}, conv, s, 0.5, 1.0)
    assert not ok and "above the band" in why
    ok, why = verdict({"status": "ok", "growth_rate": -0.21, "frequency": 2.0}, conv, s, 0.5, 1.0)
    assert not ok and "below the band" in why
    ok, why = verdict({"status": "diverged", "reason": "step 9", "growth_rate": 1.0}, conv, s, 0.5, 1.0)
    assert not ok and "diverged" in why


class Gremlin(HLM2):
    """HLM2 that multiplies the state by 1.05 every step when N < LIMIT: unstable exactly below LIMIT."""

    name = "test-gremlin"
    LIMIT = 23
    dt_threshold = math.inf

    def advance_flow(self, E):
        if self.dt > self.dt_threshold:
            E *= 1.05                        # in place: the state the scheme keeps is the amplified one
        return super().advance_flow(E)


class Broken(HLM2):
    name = "test-broken"

    def _step_impl(self):
        raise RuntimeError("this scheme always fails")


class Drifter(HLM2):
    """Grows at a rate 0.2 above the true one at every N: unstable however fine the step."""

    name = "test-drifter"

    def advance_flow(self, E):
        E *= 1.0 + 0.2 * self.dt
        return super().advance_flow(E)


class _Plugin:
    @hookimpl
    def benchsuite_schemes(self):
        return [Gremlin, Broken, Drifter]


@pytest.fixture(scope="module")
def test_registry():
    pm = new_manager()
    pm.register(_Plugin(), name="test-sweep-schemes")
    reg = Registry(pm)
    case = resolve_case(CASE)
    period = time_step(case, make_solver(case, "theodorsen"), 1)
    Gremlin.dt_threshold = period / (Gremlin.LIMIT - 0.5)      # dt > threshold  <=>  N < LIMIT
    return reg


def test_stability_bisection_finds_a_known_limit(tmp_path, test_registry):
    plan = plan_with(test_registry, schemes=["test-gremlin"], n_per_period=[60], tables="stability")
    out = run_sweep(plan, ResultsStore(tmp_path), SerialExecutor(), registry=test_registry)
    ss = out.analysis.stability["test-gremlin"]
    assert ss.status == "done" and not out.failures
    assert ss.scan.limit == Gremlin.LIMIT and ss.scan.below == Gremlin.LIMIT - 1
    below = [e for n, entries, p in ss.trail if n == Gremlin.LIMIT - 1 for e in entries]
    assert all(e[4] is False for e in below)


def test_without_an_exact_reference_a_scheme_unstable_at_every_n_is_never_stable(tmp_path, test_registry, monkeypatch):
    """Without the coupled linear system, sigma_c is the median over the schemes at the finest N, so a
    scheme that grows at every N is not measured against itself (it would pass at the finest N)."""
    from benchsuite_plugins.flow.theodorsen import Theodorsen

    monkeypatch.setattr(Theodorsen, "monolithic_matrix", lambda self, *a: None)
    plan = plan_with(test_registry, schemes=["hlm2", "ia-rk", "test-drifter"], n_per_period=[20, 60],
                     tables="stability")
    out = run_sweep(plan, ResultsStore(tmp_path), SerialExecutor(), registry=test_registry)
    an = out.analysis
    assert an.conv_source == "finest" and not out.failures
    drift = an.stability["test-drifter"]
    assert drift.status == "done" and drift.scan.limit is None and drift.scan.below == 60
    assert all(p is False for _, _, p in drift.trail)
    good = an.stability["hlm2"]
    assert good.status == "done" and good.scan.limit is not None
    for label, (g, w) in good.conv.items():                 # the median is a good scheme's growth rate
        assert sorted(an.conv_schemes[label]) == ["hlm2", "ia-rk", "test-drifter"]
        assert drift.conv[label] == (g, w)
        own = next(e[3].result for e in drift.trail[-1][1] if e[0] == label)   # its run at the finest N
        assert own["status"] == "ok" and own["growth_rate"] > g + 0.15


def test_a_stability_scan_runs_before_the_reference_runs(tmp_path, test_registry, monkeypatch):
    """A scan is a chain of runs one after another, so its next N starts before the finest-N runs that
    fix the median reference (independent of each other): a sweep stopped part way has the stability
    limits, and several workers are not left waiting at the end of a chain.  Without the coupled
    linear system the references are runs; the bounded scan needs none of them."""
    from benchsuite_plugins.flow.theodorsen import Theodorsen

    monkeypatch.setattr(Theodorsen, "monolithic_matrix", lambda self, *a: None)
    plan = plan_with(test_registry, schemes=["hlm2", "ia-rk", "test-drifter"], n_per_period=[20, 40],
                     tables="stability")
    store = ResultsStore(tmp_path)
    out = run_sweep(plan, store, SerialExecutor(), registry=test_registry)
    an = out.analysis
    assert not out.failures and all(ss.bounded_status == "done" for ss in an.stability.values())
    sub = an.conditions[0][1]
    order = [out.known[k].config for k in out.computed_keys]
    assert all(c["kind"] == "stability" for c in order)
    bounded = [t[3] for ss in an.stability.values() for t in ss.bounded_trail]
    assert len(bounded) >= 6 and all(c["vstar"] == sub for c in bounded)
    # the drifter, unstable everywhere, scans up to the finest N, whose sub-critical run is a reference
    # run too: queued first as one, it moves up once the scan asks for it, ahead of the reference runs
    # no scan asks for (hlm2's, whose scan ended lower)
    assert 40 in {t[0] for t in an.stability["test-drifter"].bounded_trail}
    assert 40 not in {t[0] for t in an.stability["hlm2"].bounded_trail}
    at = {(c["scheme"], c["n_per_period"], c["vstar"]): i for i, c in enumerate(order)}
    assert at[("test-drifter", 40, sub)] < at[("hlm2", 40, sub)]
    # every bounded-scan run starts before the first run at the other condition
    first_other = next(i for i, c in enumerate(order) if c["vstar"] != sub)
    assert max(order.index(c) for c in bounded) < first_other
    # the chains advance together: each scheme's first N before any's second
    assert {c["scheme"] for c in order[:3]} == {"hlm2", "ia-rk", "test-drifter"}


def test_hlm2_bisected_limit_passes_and_the_n_below_it_fails(tmp_path, monkeypatch):
    """The bisection ends where the verdict changes: HLM2 passes at its limit and fails one below it
    (a direct scan of every N is issue 19's spectral-radius check).  Each stability run keeps its
    result in the cache until the sweep has stored it (a sweep killed in between, here by a store
    that fails, leaves it, and the next sweep takes it); then the cache holds none."""
    import pickle

    monkeypatch.setenv("BENCHSUITE_CACHE_DIR", str(tmp_path / "cache"))
    plan = small_plan(schemes=["hlm2"], tables="stability")
    store = ResultsStore(tmp_path / "res")
    save = store.save

    def killed(cfg, *a, **k):
        if cfg.get("kind") == "stability":
            raise KeyboardInterrupt
        return save(cfg, *a, **k)

    monkeypatch.setattr(store, "save", killed)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, store, SerialExecutor())
    left = list((tmp_path / "cache").glob("runs/stability-*.pkl"))
    assert len(left) == 1 and "ended" in pickle.loads(left[0].read_bytes())
    monkeypatch.setattr(store, "save", save)
    out = run_sweep(plan, store, SerialExecutor())
    assert not list((tmp_path / "cache").glob("runs/*.pkl"))
    ss = out.analysis.stability["hlm2"]
    passed = {n: p for n, _, p in ss.trail}
    assert passed[ss.scan.limit] is True and passed[ss.scan.below] is False
    assert 5 <= ss.scan.limit <= 40


# -- reuse, force, corruption, interruption, failures ------------------------------------------------------
def test_second_sweep_reuses_everything_and_force_recomputes(tmp_path):
    store = ResultsStore(tmp_path)
    first = run_sweep(small_plan(), store, SerialExecutor())
    assert first.reused == 0 and first.computed == first.total > 10 and not first.failures
    again = run_sweep(small_plan(), store, SerialExecutor())
    assert again.computed == 0 and again.reused == first.total
    assert table(again) == table(first)
    forced = run_sweep(small_plan(), store, SerialExecutor(), force=True)
    assert forced.reused == 0 and forced.computed == first.total
    assert table(forced) == table(first)


def test_corrupt_record_is_reported_and_recomputed(tmp_path):
    store = ResultsStore(tmp_path)
    first = run_sweep(small_plan(), store, SerialExecutor())
    cfg, rec = first.analysis.flutter[("hlm2", 40)]
    text = rec.path.read_text()
    rec.path.write_text(text[: len(text) // 3])
    warnings = []
    again = run_sweep(small_plan(), store, SerialExecutor(), warn=warnings.append)
    assert again.computed == 1 and again.reused == first.total - 1
    assert len(again.corrupt) == 1 and str(rec.path) in warnings[0]
    assert table(again) == table(first)
    assert store.load(cfg) is not None                        # rewritten whole


class _InterruptAfter(SerialExecutor):
    def __init__(self, k):
        self.left = k

    def submit(self, fn, /, *args, **kwargs):
        if self.left == 0:
            raise KeyboardInterrupt
        self.left -= 1
        return super().submit(fn, *args, **kwargs)


def test_interrupted_sweep_resumes(tmp_path):
    reference = run_sweep(small_plan(), ResultsStore(tmp_path / "ref"), SerialExecutor())
    store = ResultsStore(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        run_sweep(small_plan(), store, _InterruptAfter(5))
    stored = [p for p in (tmp_path / "run").rglob("*.json") if p.parent.name != "flutter-run"]  # units, not runs
    assert len([p for p in stored if p.name != "sweep.json"]) == 5
    resumed = run_sweep(small_plan(), store, SerialExecutor())
    assert resumed.reused == 5 and resumed.computed == reference.total - 5
    assert table(resumed) == table(reference)


def test_two_sweeps_on_one_store_split_its_units(tmp_path):
    """The same sweep started twice on one store (two processes, here two threads: a claim is
    refused within a process too) computes each unit once between them, and both end with the
    whole sweep's tables; no claim is left behind."""
    import threading

    reference = run_sweep(small_plan(), ResultsStore(tmp_path / "ref"), SerialExecutor())
    store, outs = ResultsStore(tmp_path / "shared"), {}

    def sweep(name):
        outs[name] = run_sweep(small_plan(), store, SerialExecutor(), poll_s=0.05)

    threads = [threading.Thread(target=sweep, args=(n,)) for n in "ab"]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    a, b = outs["a"], outs["b"]
    assert a.computed + b.computed == reference.computed
    assert not a.failures and not b.failures
    assert table(a) == table(reference) and table(b) == table(reference)
    assert not list((tmp_path / "shared").rglob("*.claim"))
    # --force in both: each unit recomputed once between them (a record the other saved since is taken)
    forced = {}

    def again(name):
        forced[name] = run_sweep(small_plan(), store, SerialExecutor(), poll_s=0.05, force=True)

    threads = [threading.Thread(target=again, args=(n,)) for n in "ab"]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert forced["a"].computed + forced["b"].computed == reference.computed
    assert table(forced["a"]) == table(reference)


def _held_by_a_child(store, cfg):
    """A process holding ``cfg``'s claim until its stdin closes (then it dies without releasing)."""
    import subprocess
    import sys

    code = ("import json, os, sys\nfrom benchsuite.store import ResultsStore\n"
            "c = ResultsStore(sys.argv[1]).claim(json.loads(sys.argv[2]))\n"
            "print(c is not None, flush=True)\nsys.stdin.readline()\nos._exit(9)\n")
    child = subprocess.Popen([sys.executable, "-c", code, str(store.root), json.dumps(cfg)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "True"
    return child


def _end(child):
    child.stdin.close()
    child.wait(timeout=60)


@pytest.mark.parametrize("holder_fails", [False, True])
def test_a_sweep_waits_for_a_unit_another_holds(tmp_path, monkeypatch, holder_fails):
    """A unit another process holds is left to it; with nothing else left the sweep waits, then takes
    the unit over when its holder dies without storing it, or, where the holder stored a failure
    meanwhile, counts that failure rather than running the unit again at once."""
    from benchsuite.sweep import execution
    from benchsuite.sweep.estimate import plan_sweep

    plan = small_plan(tables="convergence")
    store = ResultsStore(tmp_path)
    first = plan_sweep(plan, store).needed[0]
    child = _held_by_a_child(store, first)
    waits = []

    def sleep(s):                            # the sweep waits only for units another sweep holds
        waits.append(s)
        if holder_fails:
            store.save(first, {"status": "failed", "error": "the other sweep's failure", "traceback": ""})
        _end(child)

    monkeypatch.setattr(execution, "_pause", sleep)
    try:
        out = run_sweep(plan, store, SerialExecutor(), poll_s=0.01)
    finally:
        if child.poll() is None:
            _end(child)
    key = config_key(first)
    assert waits and len(out.plan["schemes"]) * len(out.plan["n_per_period"]) == out.total
    if holder_fails:
        assert key in out.failures and "the other sweep's failure" in out.failures[key][1]
        assert out.computed == out.total - 1
    else:
        assert not out.failures and out.computed == out.total
        assert store.load(first).status != "failed"


def test_a_flutter_unit_stopped_part_way_resumes_from_its_runs(tmp_path, monkeypatch):
    """A worker's flutter search keeps each run in the store (``runs``): stopped at its third run, the
    unit computed again runs only the rest and gives the uninterrupted unit's root, runs and history
    (the first run's, read back from the store)."""
    import benchsuite.flutter as fl
    from benchsuite.sweep import units
    from benchsuite.sweep.plan import flutter_config

    plan = small_plan(schemes=["hlm2"], n_per_period=[40])
    cfg = flutter_config(plan, "hlm2", 40, plan["case_vstar"])
    plain = units.execute_unit(cfg)
    real, calls = fl.simulate, []
    monkeypatch.setattr(fl, "simulate", stopping_at(3, real))
    assert units.execute_unit(cfg, runs=str(tmp_path)).get("failed")
    assert len(list(tmp_path.rglob("flutter-run/*.json"))) == 2
    monkeypatch.setattr(fl, "simulate", lambda *a, **k: (calls.append(1), real(*a, **k))[1])
    resumed = units.execute_unit(cfg, runs=str(tmp_path))
    a, b = plain["result"], resumed["result"]
    assert b["flutter_speed_index"] == a["flutter_speed_index"] and len(calls) == len(a["runs"]) - 2
    assert [r["vstar"] for r in b["runs"]] == [r["vstar"] for r in a["runs"]]
    assert [r["growth_rate"] for r in b["runs"]] == [r["growth_rate"] for r in a["runs"]]
    assert (b["dt"], b["period"], b["dof_names"]) == (a["dt"], a["period"], a["dof_names"])
    for k in ("t", "q"):
        assert (resumed["arrays"][k] == plain["arrays"][k]).all()


def test_a_run_that_raises_is_a_recorded_failure(tmp_path, test_registry):
    store = ResultsStore(tmp_path)
    plan = plan_with(test_registry, schemes=["hlm2", "test-broken"], tables="convergence")
    out = run_sweep(plan, store, SerialExecutor(), registry=test_registry)
    assert len(out.failures) == 2                             # test-broken at N = 20 and 40
    assert all("this scheme always fails" in err for _, err in out.failures.values())
    cfg, rec = out.analysis.flutter[("test-broken", 40)]
    assert is_failed(rec) and "RuntimeError" in rec.result["error"]
    assert out.analysis.flutter[("hlm2", 40)][1].result["status"] == "ok"
    again = run_sweep(plan, store, SerialExecutor(), registry=test_registry)
    assert again.reused == 2 and len(again.failures) == 2     # failures are retried, never reused
    seen = run_sweep(plan, store, SerialExecutor(), registry=test_registry, compute=False)
    assert seen.computed == 0 and seen.reused == 2 and len(seen.failures) == 2   # stored-only: failed, not missing
    assert not seen.analysis.needed


class _KillOne(ProcessExecutor):
    """A process pool whose worker dies (os._exit) on one chosen unit."""

    def __init__(self, key, n):
        super().__init__(n)
        self.key = key

    def submit(self, fn, /, *args, **kwargs):
        if args and isinstance(args[0], dict) and config_key(args[0]) == self.key:
            return super().submit(os._exit, 7)
        return super().submit(fn, *args, **kwargs)


def test_dead_worker_is_a_failure_and_the_rest_is_kept(tmp_path):
    plan = small_plan(tables="convergence")
    reference = run_sweep(plan, ResultsStore(tmp_path / "ref"), SerialExecutor())
    cfg, _ = reference.analysis.flutter[("ia-rk", 40)]
    store = ResultsStore(tmp_path / "run")
    ex = _KillOne(config_key(cfg), 2)
    try:
        out = run_sweep(plan, store, ex)
    finally:
        ex.shutdown()
    assert list(out.failures) == [config_key(cfg)]
    assert "worker process died" in out.failures[config_key(cfg)][1]
    assert out.computed == reference.total - 1
    resumed = run_sweep(plan, store, SerialExecutor())
    assert resumed.computed == 1 and resumed.reused == reference.total - 1
    assert table(resumed) == table(reference)


# -- executors give the same tables ------------------------------------------------------------------------
def test_process_and_dask_give_the_serial_tables(tmp_path):
    from benchsuite.executors import DaskExecutor

    serial = run_sweep(small_plan(), ResultsStore(tmp_path / "s"), SerialExecutor())
    ex = ProcessExecutor(2)
    try:
        process = run_sweep(small_plan(), ResultsStore(tmp_path / "p"), ex)
    finally:
        ex.shutdown()
    dask = DaskExecutor(None, 2, processes=False)
    try:
        dasked = run_sweep(small_plan(), ResultsStore(tmp_path / "d"), dask)
    finally:
        dask.shutdown()
    assert table(process) == table(serial)
    assert table(dasked) == table(process)
    assert process.computed == dasked.computed == serial.computed


# -- the command line ----------------------------------------------------------------------------------
def _cli(tmp_path, *extra):
    return ["sweep", "--case", CASE, "--schemes", "hlm2,ia-rk", "--n-per-period", "20,40", "--periods", "6",
            "--stability-periods", "4", "--results", str(tmp_path / "results"), "--reports", str(tmp_path / "reports"),
            *extra]


def test_cli_sweep_then_reuse(tmp_path, capsys):
    assert main(_cli(tmp_path, "--executor", "serial")) == 0
    out = capsys.readouterr()
    assert "flutter speed index" in out.out and "0 of " in out.err
    # stderr is no terminal here: one line per computed unit instead of the bar
    lines = [x for x in out.err.splitlines() if " done: " in x]
    assert len(lines) == int(out.err.split(" computed")[0].split()[-1])
    assert any("flutter hlm2 N=40: ok V*_f = " in x and " runs, " in x for x in lines)
    assert (tmp_path / "reports" / CASE / "theodorsen" / "report.md").exists()
    assert main(_cli(tmp_path, "--executor", "serial", "--json")) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["counts"]["computed"] == 0 and doc["counts"]["reused"] == doc["counts"]["total"]
    assert f"{doc['counts']['total']} of {doc['counts']['total']} runs reused" in out.err
    assert {r["scheme"] for r in doc["tables"]["convergence"]} == {"hlm2", "ia-rk"}


@pytest.mark.parametrize("bad", [["--schemes", "hlm2,nope"], ["--n-per-period", ","], ["--n-per-period", "3"],
                                 ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1"], ["--tables", "x"]])
def test_cli_bad_input_is_exit_2_and_stores_nothing(tmp_path, capsys, bad):
    args = _cli(tmp_path)
    for i in range(0, len(bad), 2):                          # later options win in argparse
        args += bad[i:i + 2]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert not (tmp_path / "results").exists()


def test_the_scan_tests_every_n_up_to_its_confirmation_where_the_span_is_short():
    """Where the confirming grid point lies within DENSE_SPAN of the limit, every N between is tested:
    also where the limit is bisected below the last grid point (no grid point above confirms it) and
    where the first two grid points pass; a failing N in that span moves the claimed limit above it."""
    def run(passes, n_min=4, n_max=32):
        scan = StabilityScan(n_min, n_max, 1.5)
        while (n := scan.next_n()) is not None:
            scan.feed(n, passes(n))
        return scan

    last = run(lambda n: n >= 22)                      # grid 4, 6, 9, 14, 21, 32: the limit bisected under 32
    assert set(range(22, 33)) <= set(last.verdicts) and last.claimed()[:2] == (22, 21)
    first = run(lambda n: True)                        # 4 and 6 pass: 5 is tested too
    assert 5 in first.verdicts and first.claimed() == (4, None, [])
    hole = run(lambda n: n >= 7 and n != 12)           # passing is not monotone: the claim moves above 12
    assert hole.claimed() == (13, 12, [7, 8, 9, 10, 11])


def test_a_unit_finds_the_files_its_case_names(tmp_path):
    """A unit's configuration holds no path (its key is the same on every machine), so a worker
    rebuilding the AGARD wing from it finds the mode-shape file the case names through the
    registered case of that name; a case given as a TOML path travels with the plan's
    ``case_source`` (both were lost: every AGARD sweep unit failed with "mode shapes ... no such file")."""
    import dataclasses
    import shutil

    from benchsuite.sweep.plan import case_from_config, flutter_config
    from benchsuite_plugins.cases.toml_cases import case_dir, load_case
    from benchsuite_plugins.flow.euler3d.modes import mode_file, read_modes

    wing = default_registry().case("agard445.6")
    plan = make_plan(wing, "euler3d", "hlm4", "25")
    cfg = flutter_config(plan, "hlm4", 25, 0.38)
    assert "case_source" not in json.dumps(cfg) and str(case_dir()) not in json.dumps(cfg)
    case = case_from_config(cfg["case"], "euler3d", 0.38)
    assert read_modes(mode_file(case), 4).n_modes == 4
    # a wing of another name, from its own folder: not registered, found through the plan
    (tmp_path / "agard445.6").mkdir()
    shutil.copy(case_dir() / "agard445.6" / "agard_modes.csv", tmp_path / "agard445.6")
    toml = tmp_path / "my-wing.toml"
    toml.write_text((case_dir() / "agard445.6.toml").read_text().replace('name = "agard445.6"', 'name = "my-wing"'))
    mine = load_case(toml)
    plan = make_plan(dataclasses.replace(mine, default_solver="euler3d"), "euler3d", "hlm4", "25")
    cfg = flutter_config(plan, "hlm4", 25, 0.38)
    assert case_from_config(cfg["case"], "euler3d").source is None
    assert mode_file(case_from_config(cfg["case"], "euler3d", source=plan["case_source"])) == \
        tmp_path / "agard445.6" / "agard_modes.csv"


def test_a_finished_unit_s_line_gives_the_verdict_not_the_search_s_raw_status():
    """A search that found the root of a mode turning at 3.1 times the reference flutter frequency
    (outside 0.5-2) stored status ``ok`` (the search's own): its progress line says unstable and why."""
    from benchsuite.sweep.units import outcome_text

    rule = {"band": [0.5, 2.0], "omega_ref": 0.4225, "xtol": 1e-4}
    run = {"vstar": 0.39, "search_growth_rate": 1e-3, "frequency": 1.315, "status": "ok", "wall_time_s": 10.0}
    parasitic = {"status": "ok", "flutter_speed_index": 0.3863, "growing_frequency": 1.315, "runs": [run],
                 "parasitic_rule": rule}
    text = outcome_text(parasitic)
    assert text.startswith("unstable: root V* = 0.3863 of a parasitic mode") and "3.11x" in text
    flutter = dict(parasitic, growing_frequency=0.41, runs=[dict(run, frequency=0.41)])
    assert outcome_text(flutter) == "ok V*_f = 0.3863 (1 runs, 10 s)"
