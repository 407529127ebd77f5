"""Tests of damping and frequency identification (``benchsuite.analysis``).

Tolerances and where they come from:

* Clean signals: the matrix pencil is exact for a sum of exponentials, and so is the block-mean
  decimation, so growth rate and frequency come back to round-off; the checks ask for ``1e-6`` relative
  (to ``|s| = sqrt(sigma^2 + omega^2)`` for the growth rate, which may be zero).  Measured: at most
  ``3e-13`` over 3,000 random signals with ``sigma`` in [-0.05, 0.05], ``omega`` in [0.3, 2], 20 to 3,600
  samples per period, 3 to 20 periods.
* 1 % white noise (standard deviation 1 % of the clean signal's RMS): the checks ask for
  ``|d sigma| <= 2e-3 omega`` and ``|d omega| <= 2e-3 omega``, i.e. a damping-ratio error below 2e-3, 4 %
  of the damping-ratio scale 0.05 of these signals.  Measured over 1,000 random signals of the ranges
  above: median 9e-6, 99th percentile 1.7e-4, largest 4.4e-4 (both), so the bound has a margin of 4.5.
  The error grows as the signal decays into the noise (worst: ``sigma = -0.05``, ``omega = 0.3``, 20 samples
  per period, where the last periods are below the noise).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchsuite.analysis import (
    tail_mode,
    AnalysisError,
    Identification,
    Mode,
    growth_rate,
    log_decrement,
    matrix_pencil,
)
from benchsuite.api import BenchsuiteError

CLEAN_RTOL = 1e-6
ROUND_OFF_EXPONENT = 1e-12  # absolute, 1/time: the zero exponent of an offset
NOISE_TOL = 2e-3   # times omega, on sigma and on omega
NOISE = 0.01       # white-noise standard deviation relative to the clean RMS


def damped(sigma, omega, samples_per_period, periods, amplitude=1.0, phase=0.3, t0=0.0):
    """``t`` and ``a e^{sigma (t - t0)} cos(omega (t - t0) + phase)`` on a uniform grid."""
    dt = 2 * np.pi / omega / samples_per_period
    t = t0 + dt * np.arange(int(round(samples_per_period * periods)))
    tau = t - t0
    return t, amplitude * np.exp(sigma * tau) * np.cos(omega * tau + phase)


def add_noise(y, seed, level=NOISE):
    rng = np.random.default_rng(seed)
    return y + level * np.sqrt(np.mean(y**2)) * rng.standard_normal(y.shape)


def assert_mode(mode, sigma, omega, amplitude=None, phase=None, rtol=CLEAN_RTOL):
    # a constant offset (sigma = omega = 0) has no scale: its exponent is zero to round-off (the
    # pencil's eigenvalue 1 to a few ulps, over the 0.1 sampling interval: ~1e-15, seen 2.2e-15)
    tol = rtol * math.hypot(sigma, omega) or ROUND_OFF_EXPONENT
    assert abs(mode.growth_rate - sigma) <= tol, (mode, sigma)
    assert abs(mode.frequency - omega) <= max(rtol * omega, tol), (mode, omega)
    if amplitude is not None:
        assert mode.amplitude == pytest.approx(amplitude, rel=rtol)
    if phase is not None:
        assert abs(np.angle(np.exp(1j * (mode.phase - phase)))) <= rtol


# ------------------------------------------------------------------------------------------------
# clean single mode


@pytest.mark.parametrize("samples_per_period", [20, 3600])
@pytest.mark.parametrize("omega", [0.3, 2.0])
@pytest.mark.parametrize("sigma", [-0.05, 0.0, 0.05])
def test_clean_single_mode(sigma, omega, samples_per_period):
    t, y = damped(sigma, omega, samples_per_period, periods=10, amplitude=2.5, phase=0.3)
    modes = matrix_pencil(t, y)
    assert len(modes) == 1
    assert_mode(modes[0], sigma, omega, amplitude=2.5, phase=0.3)
    ident = growth_rate(t, y)
    assert ident.method == "matrix-pencil"
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1.0, 0.0), sigma, omega)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    sigma=st.floats(-0.05, 0.05),
    omega=st.floats(0.3, 2.0),
    log_spp=st.floats(math.log(20), math.log(3600)),
    periods=st.floats(3, 20),
    phase=st.floats(-math.pi, math.pi),
    log_amplitude=st.floats(-5, 5),
    t0=st.floats(-100, 100),
)
def test_clean_single_mode_property(sigma, omega, log_spp, periods, phase, log_amplitude, t0):
    amplitude = math.exp(log_amplitude)
    t, y = damped(sigma, omega, math.exp(log_spp), periods, amplitude, phase, t0)
    (mode,) = matrix_pencil(t, y)
    assert mode.t_ref == t[0]
    assert_mode(mode, sigma, omega, amplitude=amplitude, phase=phase)
    np.testing.assert_allclose(mode.evaluate(t), y, rtol=0, atol=1e-8 * np.max(np.abs(y)))


def test_damping_ratio():
    zeta, omega_n = 0.08, 1.3
    sigma, omega = -zeta * omega_n, omega_n * math.sqrt(1 - zeta**2)
    t, y = damped(sigma, omega, 50, 8)
    (mode,) = matrix_pencil(t, y)
    assert mode.damping_ratio == pytest.approx(zeta, rel=CLEAN_RTOL)
    ident = growth_rate(t, y)
    assert ident.damping_ratio == pytest.approx(zeta, rel=CLEAN_RTOL)
    # the definition, sign included: growing modes have negative damping ratio
    assert Mode(0.05, 2.0, 1.0, 0.0).damping_ratio == pytest.approx(-0.05 / math.hypot(0.05, 2.0))
    assert Identification(-1.0, 0.0, [], "x").damping_ratio == 1.0
    assert math.isnan(Mode(0.0, 0.0, 1.0, 0.0).damping_ratio)


# ------------------------------------------------------------------------------------------------
# noise


@pytest.mark.parametrize("samples_per_period", [20, 3600])
@pytest.mark.parametrize("omega", [0.3, 2.0])
@pytest.mark.parametrize("sigma", [-0.05, 0.0, 0.05])
def test_white_noise(sigma, omega, samples_per_period):
    t, y = damped(sigma, omega, samples_per_period, periods=10)
    seed = int(1000 * (sigma + 1) + 100 * omega + samples_per_period)
    ident = growth_rate(t, add_noise(y, seed))
    assert abs(ident.growth_rate - sigma) <= NOISE_TOL * omega
    assert abs(ident.frequency - omega) <= NOISE_TOL * omega
    # the noise-floor rule keeps the pencil from fitting the noise with spurious (growing) modes
    assert len(ident.modes) == 1


def test_noise_floor_rule_is_what_keeps_spurious_modes_out():
    t, y = damped(0.0, 1.0, 20, 10)
    yn = add_noise(y, 7)
    assert len(matrix_pencil(t, yn)) == 1
    assert len(matrix_pencil(t, yn, noise_factor=0.0)) > 10


# ------------------------------------------------------------------------------------------------
# several modes, several channels


def test_two_modes_the_growing_one_is_identified():
    t = np.arange(0.0, 200.0, 0.05)
    decaying = np.exp(-0.03 * t) * np.cos(0.5 * t + 0.1)
    growing = 0.05 * np.exp(0.01 * t) * np.cos(1.3 * t - 1.0)   # smaller, and still smaller at the end
    y = decaying + growing
    modes = matrix_pencil(t, y)
    assert len(modes) == 2
    assert_mode(modes[0], -0.03, 0.5, amplitude=1.0, phase=0.1)
    assert_mode(modes[1], 0.01, 1.3, amplitude=0.05, phase=-1.0)
    ident = growth_rate(t, y)
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), 0.01, 1.3)
    noisy = growth_rate(t, add_noise(y, 3))
    assert abs(noisy.growth_rate - 0.01) <= NOISE_TOL * 1.3
    assert abs(noisy.frequency - 1.3) <= NOISE_TOL * 1.3


def test_a_small_mode_unresolved_from_a_large_one_does_not_count():
    """Within one frequency bin 2 pi / T of a mode twenty and more times larger, a mode is not resolved
    over the window (the pencil's way of fitting a slow drift); beyond the bin, or larger, it counts."""
    t = np.arange(0.0, 26.0, 0.05)                                   # T = 26: bin 0.24
    main = np.exp(-0.008 * t) * np.cos(0.922 * t)
    twin = 0.002 * np.exp(0.0145 * t) * np.cos(0.936 * t + 0.3)      # the euler2d/EALM2 artefact's numbers
    modes = matrix_pencil(t, main + twin)
    assert len(modes) == 2 and max(m.growth_rate for m in modes) == pytest.approx(0.0145, abs=1e-4)
    ident = growth_rate(t, main + twin)
    assert ident.growth_rate == pytest.approx(-0.008, abs=1e-4) and len(ident.modes) == 1
    far = 0.002 * np.exp(0.0145 * t) * np.cos(1.3 * t + 0.3)         # outside the bin: it counts
    assert growth_rate(t, main + far).growth_rate == pytest.approx(0.0145, abs=1e-3)
    big = 0.2 * np.exp(0.0145 * t) * np.cos(0.936 * t + 0.3)         # resolved by its size: it counts
    assert growth_rate(t, main + big).growth_rate > 0.0


def test_two_channels_share_modes():
    t = np.arange(0.0, 150.0, 0.1)
    m1 = np.exp(-0.02 * t), 0.4
    m2 = np.exp(0.005 * t), 1.1
    h = 1e-3 * (1.0 * m1[0] * np.cos(m1[1] * t) + 0.5 * m2[0] * np.cos(m2[1] * t + 2.0))
    a = 2.0 * (0.2 * m1[0] * np.cos(m1[1] * t + 1.0) + 1.0 * m2[0] * np.cos(m2[1] * t - 0.5))
    modes = matrix_pencil(t, np.column_stack([h, a]))
    assert len(modes) == 2
    # amplitude = norm over channels, phase = that of the larger channel (pitch here)
    assert_mode(modes[0], 0.005, 1.1, amplitude=math.hypot(0.5e-3, 2.0), phase=-0.5)
    assert_mode(modes[1], -0.02, 0.4, amplitude=math.hypot(1e-3, 0.4), phase=1.0)
    ident = growth_rate(t, np.column_stack([h, a]))
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), 0.005, 1.1)


def test_channels_are_normalised_so_a_mode_in_a_small_channel_counts():
    # the growing mode lives only in plunge, a millionth of pitch in absolute terms: without the RMS
    # normalisation it would fall below min_amplitude_fraction and the decaying pitch mode would win
    t = np.arange(0.0, 150.0, 0.1)
    h = 1e-6 * np.exp(0.01 * t) * np.cos(1.1 * t)
    a = np.exp(-0.02 * t) * np.cos(0.4 * t)
    ident = growth_rate(t, np.column_stack([h, a]))
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), 0.01, 1.1)
    raw = matrix_pencil(t, np.column_stack([h, a]))
    assert raw[1].amplitude < 1e-3 * raw[0].amplitude


def test_channel_weights_put_the_channels_in_one_norm():
    """The counterpart for a modal structure, whose coordinates share one norm: a near-neutral
    wobble at round-off level in a coordinate that hardly moves (1e-6 of the flutter mode) counts
    when each coordinate is scaled by its RMS, and not when the channels are weighed alike (the
    weights: the square roots of the generalised stiffnesses, here 1 and 2)."""
    t = np.arange(0.0, 150.0, 0.1)
    q1 = np.exp(-0.004 * t) * np.cos(0.4 * t)
    q3 = 1e-6 * (np.exp(-0.03 * t) * np.cos(1.3 * t) + 2e-3 * np.exp(1e-4 * t) * np.cos(2.0 * t))
    y = np.column_stack([q1, q3])
    assert growth_rate(t, y).frequency == pytest.approx(2.0, abs=1e-3)          # the wobble, by RMS
    ident = growth_rate(t, y, weights=[1.0, 2.0])
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), -0.004, 0.4)
    with pytest.raises(ValueError, match="positive channel weights"):
        growth_rate(t, y, weights=[1.0, 0.0])


def test_modal_responses_carry_the_stiffness_weights_and_sections_none():
    from benchsuite.simulate import channel_weights
    from benchsuite.structure import modal_structure, typical_section

    st_ = modal_structure([2.0, 1.0], generalized_stiffnesses=[8.0, 9.0], mu=10.0, omega_ref=1.0)
    # K = diag(k_i / (m_1 omega_ref^2)) = diag(4, 4.5)
    assert channel_weights(st_) == pytest.approx((2.0, math.sqrt(4.5)))
    assert channel_weights(typical_section(a=-0.5, x_alpha=0.25, r_alpha2=0.5, omega_ratio=0.5, mu=20)) is None


@settings(max_examples=20, deadline=None, derandomize=True)
@given(log_c1=st.floats(-6, 6), log_c2=st.floats(-6, 6))
def test_growth_rate_is_invariant_to_channel_units(log_c1, log_c2):
    t = np.arange(0.0, 100.0, 0.2)
    h = np.exp(-0.01 * t) * np.cos(0.7 * t) + 0.3 * np.exp(0.02 * t) * np.cos(1.5 * t)
    a = 0.5 * np.exp(-0.01 * t) * np.cos(0.7 * t + 1) - 0.2 * np.exp(0.02 * t) * np.cos(1.5 * t + 2)
    ident = growth_rate(t, np.column_stack([10**log_c1 * h, 10**log_c2 * a]))
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), 0.02, 1.5)


def test_explicit_model_order():
    t, y = damped(-0.01, 0.8, 40, 10)
    y = y + 0.2 * np.exp(-0.1 * t)                # a real decaying exponential: 3 exponentials in all
    modes = matrix_pencil(t, y, n_modes=3)
    assert sorted(m.frequency for m in modes) == pytest.approx([0.0, 0.8], abs=1e-9)
    with pytest.raises(ValueError):
        matrix_pencil(t[:10], y[:10], n_modes=8)


# ------------------------------------------------------------------------------------------------
# offsets and non-oscillatory responses


def test_growing_exponential_with_offset():
    t = np.arange(0.0, 100.0, 0.1)
    y = 3.0 + 0.5 * np.exp(0.02 * t)
    modes = matrix_pencil(t, y)
    assert len(modes) == 2
    offset, growing = modes
    assert_mode(offset, 0.0, 0.0, amplitude=3.0, phase=0.0)
    assert_mode(growing, 0.02, 0.0, amplitude=0.5, phase=0.0)
    ident = growth_rate(t, y)
    assert ident.method == "matrix-pencil:non-oscillatory"
    assert ident.growth_rate == pytest.approx(0.02, rel=CLEAN_RTOL)
    assert ident.frequency == 0.0


def test_offset_is_never_the_growth_rate_of_a_decaying_oscillation():
    # a static deflection (z = 1, sigma = 0) beside a decaying flutter mode must not read as neutral
    t, y = damped(-0.02, 0.7, 30, 10)
    ident = growth_rate(t, 3.0 + y)
    assert ident.method == "matrix-pencil"
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), -0.02, 0.7)
    (offset,) = [m for m in ident.modes if m.frequency == 0.0]
    assert abs(offset.growth_rate) < 1e-9


# ------------------------------------------------------------------------------------------------
# windows, decimation, sampling


@pytest.mark.parametrize("period", [None, 2 * np.pi / 0.9])
def test_last_periods_leaves_the_start_up_transient_out(period):
    t, y = damped(0.004, 0.9, 60, 20)
    startup = t < 2 * (2 * np.pi / 0.9)
    y = y + np.where(startup, 0.5 * np.sin(3.0 * t) * (1 - t / t[startup][-1]), 0.0)  # not an exponential
    ident = growth_rate(t, y, last_periods=10, period=period)
    assert_mode(Mode(ident.growth_rate, ident.frequency, 1, 0), 0.004, 0.9)
    assert len(ident.modes) == 1
    assert ident.modes[0].t_ref == pytest.approx(t[-1] - 10 * 2 * np.pi / 0.9, abs=2 * (t[1] - t[0]))


def test_decimation_keeps_a_weak_high_frequency_mode_unaliased():
    # 72,000 samples at 3,600 per period of the main mode; a 1 % mode at 10 times its frequency must not
    # alias when the record is block-averaged down to a few hundred samples
    t = np.arange(72_000) * (2 * np.pi / 3600)
    y = np.exp(0.01 * t) * np.cos(t) + 0.01 * np.exp(-0.01 * t) * np.cos(10 * t + 1.0)
    for max_samples in (400, 1200):
        main, high = matrix_pencil(t, y, max_samples=max_samples)
        assert_mode(main, 0.01, 1.0, amplitude=1.0, phase=0.0)
        assert_mode(high, -0.01, 10.0, amplitude=0.01, phase=1.0, rtol=1e-5)


def test_long_record_of_many_periods():
    # 1,000 periods at 70 samples each: the band forbids decimating to 400 samples; rows are thinned
    t = np.arange(72_000) * 0.1
    y = np.exp(-0.001 * t) * np.cos(0.9 * t)
    (mode,) = matrix_pencil(t, np.column_stack([y, -2 * y]))
    assert_mode(mode, -0.001, 0.9, amplitude=math.sqrt(5), phase=np.pi)   # phase of the -2y channel


def test_complex_signal_keeps_signed_frequencies():
    t = np.arange(0.0, 60.0, 0.1)
    y = 2.0 * np.exp((-0.01 - 0.8j) * t) + 0.5j * np.exp((0.02 + 1.5j) * t)
    modes = matrix_pencil(t, y)
    assert len(modes) == 2
    assert_mode(modes[0], -0.01, -0.8, amplitude=2.0, phase=0.0)
    assert_mode(modes[1], 0.02, 1.5, amplitude=0.5, phase=np.pi / 2)


def test_non_uniform_sampling_raises():
    rng = np.random.default_rng(0)
    t, y = damped(0.0, 1.0, 20, 5)
    jittered = t + 1e-3 * (t[1] - t[0]) * rng.standard_normal(t.size)
    for func in (matrix_pencil, growth_rate, log_decrement):
        with pytest.raises(ValueError, match="not uniform"):
            func(jittered, y)
    with pytest.raises(AnalysisError):
        matrix_pencil(np.concatenate([t[:50], t[51:]]), np.concatenate([y[:50], y[51:]]))
    assert issubclass(AnalysisError, BenchsuiteError)


def test_accumulated_clock_counts_as_uniform():
    dt = 2 * np.pi / 3600
    t = np.cumsum(np.full(72_000, dt)) - dt        # t += dt, round-off and all
    y = np.cos(t)
    (mode,) = matrix_pencil(t, y)
    assert_mode(mode, 0.0, 1.0)


def test_bad_shapes_raise():
    t, y = damped(0.0, 1.0, 20, 5)
    with pytest.raises(ValueError):
        matrix_pencil(t, y[:-1])
    with pytest.raises(ValueError):
        matrix_pencil(t, y[:, None, None])
    with pytest.raises(ValueError):
        matrix_pencil(t[::-1], y)
    with pytest.raises(ValueError):
        matrix_pencil(t, np.where(t > 1, np.nan, y))


# ------------------------------------------------------------------------------------------------
# logarithmic decrement cross-check


@pytest.mark.parametrize("sigma", [-0.05, 0.0, 0.05])
def test_log_decrement_agrees_with_matrix_pencil(sigma):
    # 37.3 samples per period, so the sampled peaks do not repeat and the parabola's error shows
    t, y = damped(sigma, 0.7, 37.3, 12, phase=0.4)
    y = 1.5 + y
    ld = log_decrement(t, y)
    mp = growth_rate(t, y)
    assert ld.method == "log-decrement"
    assert abs(ld.growth_rate - mp.growth_rate) <= 1e-4 * 0.7
    assert abs(ld.frequency - mp.frequency) <= 1e-4 * 0.7
    # with 1 % noise the peak fit is the cruder of the two, but still within 2 % of omega
    noisy = add_noise(y - 1.5, 11) + 1.5
    ld, mp = log_decrement(t, noisy), growth_rate(t, noisy)
    assert abs(mp.growth_rate - sigma) <= NOISE_TOL * 0.7
    assert abs(ld.growth_rate - sigma) <= 2e-2 * 0.7
    assert abs(ld.frequency - 0.7) <= 2e-2 * 0.7


def test_log_decrement_needs_cycles():
    t = np.linspace(0.0, 1.0, 50)
    with pytest.raises(ValueError):
        log_decrement(t, np.cos(t))


# -- the growing mode of a run that diverged within a few steps -------------------------------------

@pytest.mark.parametrize("sigma, omega", [(0.8, 1.3), (0.4, 2.0), (1.5, 0.0)])
def test_tail_mode_recovers_a_growing_sinusoid_from_its_last_samples(sigma, omega):
    """One growing sinusoid in the third coordinate beside a decaying one and a constant: the pole of
    ``e^{(sigma + i omega) t}`` by hand, from 7 samples."""
    dt = 0.7
    t = 3.0 + dt * np.arange(7)
    q = np.column_stack([np.exp(-0.5 * t) * np.cos(2 * t), np.full_like(t, 0.01),
                         1e-3 * np.exp(sigma * (t - 3.0)) * np.cos(omega * (t - 3.0) + 0.3)])
    m = tail_mode(t, q)
    assert m["coordinate"] == 2
    assert m["sigma"] == pytest.approx(sigma, abs=1e-9)
    assert m["omega"] == pytest.approx(omega, abs=1e-9)
    assert m["growth_per_sample"] == pytest.approx(math.exp(sigma * dt), rel=1e-9)


def test_tail_mode_names_the_step_s_nyquist_frequency_for_a_mode_that_turns_every_step():
    """A parasitic root of a multistep integrator at z = -1.8: the sign flips every step, so it turns at
    pi / dt and grows by 1.8 a step (sigma = ln 1.8 / dt)."""
    dt = 0.25
    t = dt * np.arange(6)
    q = np.column_stack([np.linspace(0.0, 0.01, 6), np.r_[0.0, 1e-3 * (-1.8) ** np.arange(5)]])
    m = tail_mode(t, q)
    assert m["coordinate"] == 1
    assert m["omega"] == pytest.approx(math.pi / dt, rel=1e-9)
    assert m["sigma"] == pytest.approx(math.log(1.8) / dt, rel=1e-9)


def test_tail_mode_takes_the_coordinate_that_grew_not_one_dragged_at_the_end():
    """The AGARD wing's IALM2 at N = 21 (its stored run, rounded): the fourth coordinate grows from
    1e-4 to 0.89 turning every step or so, while the first, the flutter mode at 0.01-0.02, is dragged
    to -0.013 at the last step; the fourth carries the growth."""
    q1 = [0.0, .00687, .01237, .01623, .0184, .01906, .01812, .0171, .01395, .00977, .01352, -.01264]
    q4 = [0.0, -.00011, -.00074, .00039, .00024, -.00379, .01307, -.02352, .0128, .08764, -.38433, .88639]
    m = tail_mode(np.arange(12.0), np.column_stack([q1, q4]))
    assert m["coordinate"] == 1 and m["growth_per_sample"] > 2


def test_tail_mode_needs_four_uniform_samples_of_something_that_grows():
    t = np.arange(6.0)
    assert tail_mode(t[:3], np.ones((3, 2))) is None
    assert tail_mode(t, np.exp(-t)[:, None]) is None                 # decays
    assert tail_mode(np.r_[0.0, 1.0, 2.0, 3.5, 4.0, 5.0], np.exp(t)[:, None]) is None    # not uniform


def test_tail_mode_survives_what_an_old_or_foreign_store_may_hold():
    """Non-finite samples are dropped, a last sample off a decimated history's stride is dropped, a
    coordinate still at rest over the first half is not taken for the growing one (by hand: the first
    grows by 2 a step, the second creeps from 0 to 3e-12), mismatched shapes give ``None``."""
    t = np.arange(6.0)
    grow = (-2.0) ** t
    m = tail_mode(np.r_[t, 6.0], np.column_stack([np.r_[grow, np.nan], np.zeros(7)]))
    assert m["coordinate"] == 0 and m["growth_per_sample"] == pytest.approx(2.0, rel=1e-9)
    m = tail_mode(np.r_[t, 5.5], np.column_stack([np.r_[grow, -40.0], np.zeros(7)]))   # stride 1, then 0.5
    assert m["dt"] == 1.0 and m["growth_per_sample"] == pytest.approx(2.0, rel=1e-9)
    m = tail_mode(t[:5], np.column_stack([grow[:5], [0, 0, 1e-12, 2e-12, 3e-12]]))
    assert m["coordinate"] == 0 and m["omega"] == pytest.approx(math.pi, rel=1e-9)
    assert tail_mode(t, np.ones((5, 2))) is None and tail_mode([], []) is None
