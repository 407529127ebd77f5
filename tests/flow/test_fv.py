"""What the finite-volume solvers share (``plugins/flow/fv``): the BDF coefficients and the steady cache.

The BDF check is independent of the table in the module: a BDF-k step is exact for polynomials of
degree k, ``phi U(t_n+1) - S^n = dt U'(t_n+1)`` (Hairer & Wanner, Solving ODEs II, sec. III.1).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchsuite_plugins.flow.fv.dual_time import bdf_step, load_steady, save_steady


@pytest.mark.parametrize("time_order, steps, have_previous, degree", [
    (1, 0, False, 1), (2, 0, False, 1), (2, 1, True, 2), (3, 1, True, 2), (3, 2, True, 3), (3, 5, True, 3)])
def test_bdf_steps_are_exact_for_polynomials_of_their_order(time_order, steps, have_previous, degree):
    step = bdf_step(time_order, steps, have_previous)
    assert not step.trapezoidal
    dt, t1 = 0.3, 1.7
    for k in range(degree + 1):
        u = lambda t: t**k  # noqa: E731
        du = k * t1 ** (k - 1) if k else 0.0
        lhs = step.phi * u(t1) - (step.c1 * u(t1 - dt) + step.c2 * u(t1 - 2 * dt) + step.c3 * u(t1 - 3 * dt))
        assert lhs == pytest.approx(dt * du, abs=1e-12), (k, step)
    # and not of the next degree (the order is not higher than declared)
    k = degree + 1
    lhs = step.phi * t1**k - (step.c1 * (t1 - dt) ** k + step.c2 * (t1 - 2 * dt) ** k + step.c3 * (t1 - 3 * dt) ** k)
    assert abs(lhs - dt * k * t1 ** (k - 1)) > 1e-6


def test_bdf3_starts_with_a_trapezoidal_step():
    first = bdf_step(3, 0, False)
    assert first.trapezoidal and (first.c1, first.phi) == (2.0, 2.0)


def test_the_steady_cache_round_trips_and_refuses_another_shape(tmp_path):
    U = np.random.default_rng(0).standard_normal((4, 3, 4))
    save_steady(tmp_path / "s.npy", U, {"cl": 0.3})
    got, info = load_steady(tmp_path / "s.npy", (4, 3, 4))
    np.testing.assert_array_equal(got, U)
    assert info == {"cl": 0.3}
    assert load_steady(tmp_path / "s.npy", (4, 3, 5)) is None
    assert load_steady(tmp_path / "missing.npy", (4, 3, 4)) is None
    (tmp_path / "s.json").write_text("{not json")
    assert load_steady(tmp_path / "s.npy", (4, 3, 4)) is None


def _has_cuda() -> bool:
    import shutil

    return shutil.which("nvidia-smi") is not None


@pytest.mark.skipif(_has_cuda(), reason="a CUDA device is here: arch=cuda runs (issue 16: never required)")
@pytest.mark.parametrize("case, solver", [("isogai-a", "euler2d"), ("agard445.6", "euler3d")])
def test_arch_cuda_without_a_device_is_one_clear_line_and_exit_2(case, solver, tmp_path):
    """Taichi asked for CUDA where there is none falls back to the CPU with a warning only; the
    solvers' ``arch=cuda`` refuses instead (a user asked for the GPU), before any flow is computed,
    with nothing stored."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, BENCHSUITE_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-m", "benchsuite.cli", "run", "--case", case, "--solver", solver,
                          "--set", "arch=cuda", "--scheme", "hlm4"], env=env, capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    errors = [line for line in out.stderr.splitlines() if line.startswith("error:")]
    assert errors == ["error: arch=cuda: Taichi finds no CUDA device on this machine (it would run on the CPU); "
                      "use arch=cpu"]
    assert not list((tmp_path / "cache").rglob("*.npz")) and not (tmp_path / "results").exists()


def test_a_process_runs_taichi_on_one_arch():
    """Taichi initialises once a process: a solver asking for another backend afterwards is an error
    naming both, not a silent run on the first; the default arch is the CPU and leaves keys alone."""
    from benchsuite.api import stored_settings
    from benchsuite.errors import SettingsError
    from benchsuite_plugins.flow.euler3d.solver import Euler3D
    from benchsuite_plugins.flow.fv.taichi_setup import ensure_taichi, taichi_arch

    ensure_taichi()
    assert taichi_arch() == "cpu"
    ensure_taichi(arch="cpu")
    with pytest.raises(SettingsError, match="runs on cpu in this process"):
        ensure_taichi(arch="cuda")
    with pytest.raises(SettingsError, match="arch: one of cpu, cuda"):
        ensure_taichi(arch="metal")
    assert "arch" not in stored_settings(Euler3D.settings_spec, Euler3D().settings)
    assert stored_settings(Euler3D.settings_spec, Euler3D(arch="cuda").settings)["arch"] == "cuda"
