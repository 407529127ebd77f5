"""What a new user meets around the edges of a run (issue 18), run as a user would: the command's
exit code and its one line, no traceback, no process left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from benchsuite.cli import ExitCode, main


def _one_line_error(capsys, *args) -> str:
    rc = main(list(args))
    err = capsys.readouterr().err
    assert rc == ExitCode.USAGE_ERROR, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("item", ["mu=nan", "structure.mu=inf", "case.vstar=nan", "vstar=-inf"])
def test_non_finite_values_are_refused_before_numpy_sees_them(capsys, item):
    err = _one_line_error(capsys, "run", "--case", "typical-section", "--set", item)
    assert "finite" in err or "positive" in err


def test_non_finite_case_file_values_are_refused(tmp_path, capsys):
    from benchsuite_plugins.cases.toml_cases import case_dir

    import re

    src = (case_dir() / "typical-section.toml").read_text()
    f = tmp_path / "bad.toml"
    f.write_text(re.sub(r"(?m)^vstar = .*$", "vstar = nan", src, count=1))
    err = _one_line_error(capsys, "run", "--case", str(f))
    assert "vstar" in err and "finite" in err


def test_a_run_too_large_for_memory_is_refused_with_its_estimate(capsys):
    err = _one_line_error(capsys, "run", "--case", "typical-section", "--n-per-period", "1000000000")
    assert "GiB" in err and "time history" in err


def _descendants(pid: int) -> list[int]:
    parents: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    parents[int(d)] = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parents.items() if pp == p]
        out += kids
        todo += kids
    return out


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to find the workers")
def test_a_killed_sweep_leaves_no_worker_behind(tmp_path):
    """``kill -9`` of a sweep with the process executor: its workers (children of the fork server),
    the fork server and the resource tracker are all gone within a few seconds (they stayed ten
    minutes and more before the workers watched their sweep)."""
    cmd = [sys.executable, "-m", "benchsuite.cli", "sweep", "--case", "typical-section", "--solver", "theodorsen",
           "--schemes", "hlm4,ia-rk", "--n-per-period", "3600,4000", "--results", str(tmp_path / "r"),
           "--reports", str(tmp_path / "p"), "--executor", "process", "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        procs: list[int] = []
        deadline = time.time() + 60
        while time.time() < deadline and len(procs) < 3:      # fork server, resource tracker, workers
            time.sleep(0.5)
            procs = _descendants(proc.pid)
        assert len(procs) >= 3, f"the sweep started no workers: {procs}"
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.time() + 15
        while time.time() < deadline and any(_running(p) for p in procs):
            time.sleep(0.5)
        left = [p for p in procs if _running(p)]
        assert not left, f"processes left behind by the killed sweep: {left}"
    finally:
        for p in _descendants(proc.pid):
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass
