"""Damping and frequency identification of aeroelastic responses.

A linear(ised) aeroelastic response is a sum of damped complex exponentials,

.. math::
    y(t_k) = \\sum_{m=1}^{M} R_m z_m^{k}, \\qquad z_m = e^{s_m \\Delta t}, \\qquad
    s_m = \\sigma_m + i \\omega_m ,

and flutter is the speed index ``vstar`` at which the growth rate ``sigma`` of the dominant oscillatory
mode crosses zero.  :func:`~benchsuite.pencil.matrix_pencil` finds the poles ``s_m`` and residues ``R_m`` of uniformly
sampled, possibly multi-channel data (Hua & Sarkar 1990; Sarkar & Pereira 1995);
:func:`growth_rate` applies it to the last few periods of a response and picks the growing mode the
flutter search needs; :func:`log_decrement` is the classical peak-envelope fit, kept as a cross-check; :func:`tail_mode` the
mode that grows at the end of a run too short for either (one that diverged within a few steps).

The matrix pencil's references are in :mod:`benchsuite.pencil` (Hua & Sarkar 1990; Sarkar & Pereira 1995).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from benchsuite.pencil import (BAND_FRACTION, UNIFORM_RTOL, AnalysisError, Identification, Mode,  # noqa: F401
                               _as_samples, _dominant_frequency, _matrix_pencil, matrix_pencil)

__all__ = [
    "AnalysisError",
    "Identification",
    "Mode",
    "growth_rate",
    "log_decrement",
    "tail_mode",
    "matrix_pencil",
]


# --------------------------------------------------------------------------------------------------
# growth rate of the dominant oscillatory response


def growth_rate(
    t: ArrayLike,
    y: ArrayLike,
    last_periods: float | None = None,
    period: float | None = None,
    min_amplitude_fraction: float = 1e-3,
    *,
    resolution_fraction: float = 0.05,
    n_modes: int | None = None,
    tol: float = 1e-6,
    noise_factor: float = 8.0,
    max_samples: int | None = 400,
    weights: ArrayLike | None = None,
) -> Identification:
    """Growth rate and frequency of the fastest-growing significant oscillatory mode of a response.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Uniform sample times.
    y : array_like, shape (n_samples,) or (n_samples, n_channels)
        The response (plunge and pitch, say).  Each channel is divided by its RMS about its mean over the
        analysed window, so that channels of different units weigh alike.
    last_periods : float, optional
        Analyse only the last ``last_periods`` periods (all samples if ``None``), to leave start-up
        transients out.
    period : float, optional
        The period used with ``last_periods``; by default that of the highest spectral peak.
    min_amplitude_fraction : float
        Modes whose largest envelope in the window, ``a max(1, e^{sigma T})``, is below this fraction of
        the largest mode's are negligible.
    resolution_fraction : float
        A mode within one frequency bin, ``2 pi / T``, of another mode whose envelope is more than
        ``1 / resolution_fraction`` times its own is not resolved from it over the window and does not
        count (notes).
    n_modes, tol, noise_factor, max_samples
        Passed to :func:`matrix_pencil`.
    weights : array_like, optional
        One factor per channel that puts the channels in one norm: each channel is multiplied by its
        weight instead of divided by its RMS.  For a modal structure the square roots of the generalised
        stiffnesses (the response in the structure's strain energy,
        :attr:`~benchsuite.simulate.Response.channel_weights`): a mode that moves the wing by a
        thousandth of the flutter mode then weighs as little as it is, where the RMS scaling would let
        round-off of a nearly still coordinate pass as a significant mode.

    Returns
    -------
    Identification
        ``growth_rate`` and ``frequency`` of the chosen mode, and the significant modes (normalised
        channel units, ``t_ref`` at the window's start).

    Notes
    -----
    A mode is oscillatory when it turns by at least half a cycle over the window, ``omega T >= pi``;
    a constant offset (a static aeroelastic deflection, ``z = 1``) is therefore never chosen.  The
    identified growth rate is

    .. math::
        \\sigma = \\max \\{\\sigma_m : \\omega_m T \\ge \\pi,\\;
        a_m \\max(1, e^{\\sigma_m T}) \\ge f \\max_n a_n \\max(1, e^{\\sigma_n T})\\},

    the quantity whose root in ``vstar`` is the flutter speed.  A mode within ``2 pi / T`` in frequency
    of a mode ``1 / resolution_fraction`` times larger is left out of that maximum: two modes so close
    cannot be told apart over the window, and such a pair is how the pencil fits one mode whose
    frequency or damping drifts slowly (a nonlinear flow's response as its amplitude decays), with a
    small member that may grow.  Measured: the Isogai section on ``euler2d`` with EALM2 at N = 128,
    V* = 0.729, gave a member of amplitude 0.1 % growing at +0.0118 beside the mode decaying at
    -0.0082 that the other schemes' identical responses show.  If no oscillatory mode is significant
    (static divergence, say) the largest ``sigma`` of the significant non-oscillatory modes is returned,
    with ``method="matrix-pencil:non-oscillatory"``.  A real growing mode beside a decaying oscillation
    is not reported in the oscillatory case; inspect ``modes`` for divergence.
    """
    t, Yt, dt = _as_samples(t, y)
    if last_periods is not None:
        if period is None:
            period = 2 * np.pi / _dominant_frequency(Yt, dt)
        start = int(np.searchsorted(t, t[-1] - last_periods * period - 0.5 * dt))
        start = max(0, min(start, t.size - 16))
        t, Yt = t[start:], Yt[:, start:]
    if weights is not None:
        w = np.asarray(weights, dtype=float).ravel()
        if w.shape != (Yt.shape[0],) or not np.all(w > 0):
            raise ValueError(f"growth_rate: {Yt.shape[0]} positive channel weights expected, got {w.tolist()}")
        scale = 1.0 / w
    else:
        scale = np.sqrt(np.mean(np.abs(Yt - Yt.mean(axis=1, keepdims=True)) ** 2, axis=1))
        rms = np.sqrt(np.mean(np.abs(Yt) ** 2, axis=1))
        scale = np.where(scale > 1e-12 * rms, scale, rms)
        scale[scale == 0] = 1.0
    modes = _matrix_pencil(float(t[0]), dt, Yt / scale[:, None], n_modes, tol, None, noise_factor,
                           max_samples, 8.0, 1.0 / 3.0)
    T = t[-1] - t[0]

    def envelope(mode: Mode) -> float:
        return mode.amplitude * math.exp(max(0.0, min(mode.growth_rate * T, 700.0)))

    if not modes:
        return Identification(math.nan, math.nan, [], "matrix-pencil")
    largest = max(envelope(m) for m in modes)
    significant = [m for m in modes if envelope(m) >= min_amplitude_fraction * largest]
    bin_width = 2.0 * np.pi / T
    significant = [m for m in significant if not any(
        abs(abs(n.frequency) - abs(m.frequency)) < bin_width and envelope(m) < resolution_fraction * envelope(n)
        for n in significant if n is not m)]
    oscillatory = [m for m in significant if abs(m.frequency) * T >= np.pi]
    method = "matrix-pencil"
    if not oscillatory:
        oscillatory, method = significant, "matrix-pencil:non-oscillatory"
    chosen = max(oscillatory, key=lambda m: m.growth_rate)
    return Identification(growth_rate=chosen.growth_rate, frequency=abs(chosen.frequency),
                          modes=significant, method=method)


# --------------------------------------------------------------------------------------------------
# logarithmic decrement


def log_decrement(t: ArrayLike, y: ArrayLike) -> Identification:
    """Growth rate from a straight-line fit to the log of the peak envelope (a robust cross-check).

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Uniform sample times.
    y : array_like, shape (n_samples,)
        One channel of an oscillatory response with at least two full cycles.

    Returns
    -------
    Identification
        ``method="log-decrement"``; one mode, whose amplitude is the fitted half peak-to-peak height at
        the first crest-trough midpoint ``t_ref`` (phase not identified, set to 0).

    Notes
    -----
    For ``y = c + a e^{sigma t} cos(omega t + phi)`` the extrema are one half-period apart and the half
    peak-to-peak heights ``h_k = (y_max,k - y_min,k) / 2`` of successive maximum/minimum pairs satisfy
    ``h_k ∝ e^{sigma t_k}``, whatever the offset ``c``; so

    .. math::
        \\ln h_k = \\ln h_0 + \\sigma t_k, \\qquad \\omega = \\frac{2\\pi}{\\overline{t_{k+1} - t_k}},

    with ``sigma`` from a least-squares line, i.e. the logarithmic decrement ``delta = -sigma T``
    averaged over all cycles (the logarithmic decrement of any vibrations text, e.g. L. Meirovitch,
    *Elements of Vibration Analysis*, 2nd ed., McGraw-Hill, 1986).
    Extrema are the highest (lowest) samples within 0.7 of the dominant period, which ignores noise
    wiggles; their heights and times are refined by a parabola through the three samples around each.
    The fit assumes one mode: with several, it follows their beating.
    """
    from scipy.signal import find_peaks  # scipy.signal takes ~1 s to import; only this needs it

    t, Yt, dt = _as_samples(t, y)
    if Yt.shape[0] != 1 or np.iscomplexobj(Yt):
        raise AnalysisError("log_decrement takes one real channel")
    x = Yt[0]
    # one extremum per crest and per trough: peaks at least 0.7 of the dominant period apart
    distance = max(1, int(0.7 * 2 * np.pi / _dominant_frequency(Yt, dt) / dt))
    maxima = find_peaks(x, distance=distance)[0]
    minima = find_peaks(-x, distance=distance)[0]
    idx = np.concatenate([maxima, minima])
    is_max = np.concatenate([np.ones(maxima.size, bool), np.zeros(minima.size, bool)])
    order = np.argsort(idx)
    idx, is_max = idx[order], is_max[order]
    # parabola through the three samples around each extremum
    a, b, c = x[idx - 1], x[idx], x[idx + 1]
    den = a - 2 * b + c
    delta = np.clip(0.5 * (a - c) / np.where(den != 0, den, 1.0), -0.5, 0.5) * (den != 0)
    t_ext = t[idx] + delta * dt
    y_ext = b - 0.25 * (a - c) * delta
    # keep maxima and minima alternating (of a run of one kind, the most extreme)
    keep_t: list[float] = []
    keep_y: list[float] = []
    keep_max: list[bool] = []
    for tk, yk, mk in zip(t_ext, y_ext, is_max):
        if keep_max and keep_max[-1] == mk:
            if (yk > keep_y[-1]) == mk:
                keep_t[-1], keep_y[-1] = tk, yk
            continue
        keep_t.append(tk)
        keep_y.append(yk)
        keep_max.append(mk)
    te, ye = np.array(keep_t), np.array(keep_y)
    if te.size < 4:
        raise AnalysisError("log_decrement needs at least two full cycles")
    # max-to-min and min-to-max heights both scale as e^{sigma t_mid}, t_mid the pair's midpoint
    h = 0.5 * np.abs(np.diff(ye))
    t_mid = 0.5 * (te[1:] + te[:-1])
    sigma, log_h0 = np.polyfit(t_mid - t_mid[0], np.log(h), 1)
    omega = np.pi / np.mean(np.diff(te))
    mode = Mode(growth_rate=float(sigma), frequency=float(omega), amplitude=float(np.exp(log_h0)),
                phase=0.0, t_ref=float(t_mid[0]))
    return Identification(growth_rate=float(sigma), frequency=float(omega), modes=[mode],
                          method="log-decrement")


# --------------------------------------------------------------------------------------------------
# the growing mode of a run that diverged within a few steps


def _two_pole(y: np.ndarray) -> complex:
    """The larger pole of the two-pole linear prediction ``y_{k+2} = a y_{k+1} + b y_k`` (least squares)."""
    A = np.column_stack([y[1:-1], y[:-2]])
    if not np.any(A):
        return 0j
    (a, b), *_ = np.linalg.lstsq(A, y[2:], rcond=None)
    z = np.roots([1.0, -a, -b])
    return complex(z[np.argmax(np.abs(z))])


def tail_mode(t: ArrayLike, q: ArrayLike, last: int = 8) -> dict | None:
    """The mode growing at the end of a response, from its last samples alone.

    A two-pole linear prediction of each coordinate's last ``last`` (at least 4) uniformly spaced
    samples, ``y_{k+2} = a y_{k+1} + b y_k`` (least squares; exact for one damped or growing
    sinusoid), gives the poles ``z`` of ``z^2 = a z + b`` of the coordinate that grew the most (its
    largest ``|q_i|`` over the last three samples against its largest over the first half, the
    start's zero excepted: a run that diverges drags every coordinate at its very end, so a pole
    alone would not tell which carries the growth), and of its larger pole ``s = log(z) / dt``: ``{"coordinate": i,
    "growth_per_sample": |z|, "sigma": Re s, "omega": |Im s|, "dt": dt}`` (``dt`` the samples'
    spacing).  ``omega = pi / dt`` is a mode that changes sign every sample: where every step is
    sampled, the step's Nyquist frequency, where a time integrator's parasitic root lives (a history
    decimated to every ``k``-th step aliases it).  Non-finite samples are dropped, and a last sample
    off a decimated history's stride.  ``None`` where fewer than 4 samples are left, they are not
    uniform, or nothing grows (``|z| <= 1``).
    """
    t = np.asarray(t, float).ravel()
    q = np.asarray(q, float)
    if len(t) < 4 or q.size % len(t) or q.shape[0] != len(t):
        return None
    q = q.reshape(len(t), -1)
    keep = np.isfinite(t) & np.all(np.isfinite(q), axis=1)
    t, q = t[keep], q[keep]
    if len(t) >= 5 and abs((t[-1] - t[-2]) - (t[1] - t[0])) > 1e-6 * (t[1] - t[0]):
        t, q = t[:-1], q[:-1]                   # a last sample off a decimated history's stride
    if len(t) < 4:
        return None
    dt = float(t[1] - t[0])
    if dt <= 0 or np.max(np.abs(np.diff(t) - dt)) > UNIFORM_RTOL * dt + 8 * np.finfo(float).eps * np.max(np.abs(t)):
        return None
    head = np.abs(q[1:max(2, len(t) // 2)]).max(axis=0)
    head = np.maximum(head, 1e-9 * max(float(head.max()), float(np.abs(q).max()), np.finfo(float).tiny))
    grew = np.abs(q[-3:]).max(axis=0) / head    # a coordinate still at rest early counts from a floor
    i = int(np.argmax(grew))
    z = _two_pole(q[-min(max(int(last), 4), len(t)):, i])
    if not abs(z) > 1.0:
        return None
    s = np.log(z) / dt
    return {"coordinate": i, "growth_per_sample": float(abs(z)), "sigma": float(s.real), "omega": float(abs(s.imag)),
            "dt": dt}
