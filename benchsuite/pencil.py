"""The matrix pencil: poles and residues of uniformly sampled sums of damped complex exponentials.

.. math::
    y(t_k) = \\sum_{m=1}^{M} R_m z_m^{k}, \\qquad z_m = e^{s_m \\Delta t}, \\qquad
    s_m = \\sigma_m + i \\omega_m

(Hua & Sarkar 1990; Sarkar & Pereira 1995), with the sampling checks and spectra it needs; the
identification of a response's growth rate on top of it is :mod:`benchsuite.analysis`.

References
----------
.. [1] Y. Hua and T. K. Sarkar, "Matrix pencil method for estimating parameters of exponentially
   damped/undamped sinusoids in noise", IEEE Trans. Acoust., Speech, Signal Process. 38(5),
   814-824, 1990.
.. [2] T. K. Sarkar and O. Pereira, "Using the matrix pencil method to estimate the parameters of a
   sum of complex exponentials", IEEE Antennas and Propagation Magazine 37(1), 48-55, 1995.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from benchsuite.api import BenchsuiteError

__all__ = ["AnalysisError", "Identification", "Mode", "matrix_pencil"]

#: Relative deviation of ``t`` from an exact grid ``t0 + k dt`` (in units of ``dt``) that still counts
#: as uniform sampling; clocks accumulated as ``t += dt`` add about ``n eps |t|`` on top of this.
UNIFORM_RTOL = 1e-6

#: Spectral magnitude, relative to the peak, above which a frequency is "in the band" when the
#: decimation factor is chosen (Hann window; its side lobes fall below 1e-3 within ~7 bins).
BAND_FRACTION = 1e-3


class AnalysisError(BenchsuiteError, ValueError):
    """Bad input to an identification: non-uniform sampling, mismatched shapes, too few samples."""


def _damping_ratio(sigma: float, omega: float) -> float:
    r = math.hypot(sigma, omega)
    return -sigma / r if r > 0 else math.nan


@dataclass(frozen=True)
class Mode:
    """One identified damped exponential.

    .. math::
        x(t) \\approx \\operatorname{Re}\\left[a\\, e^{i\\varphi}\\,
        e^{(\\sigma + i\\omega)(t - t_\\mathrm{ref})}\\right]

    Attributes
    ----------
    growth_rate : float
        ``sigma`` in 1/time unit; positive means growing.
    frequency : float
        ``omega`` in rad per time unit; ``>= 0`` for real signals (each conjugate pair is reported once,
        with the amplitude of the pair, i.e. twice the residue's magnitude).
    amplitude : float
        ``a``, the magnitude at ``t_ref``; for several channels the 2-norm over channels.
    phase : float
        ``phi`` in rad at ``t_ref`` (of the channel with the largest amplitude).
    t_ref : float
        Time at which ``amplitude`` and ``phase`` hold: the first sample analysed.
    """

    growth_rate: float
    frequency: float
    amplitude: float
    phase: float
    t_ref: float = 0.0

    @property
    def damping_ratio(self) -> float:
        """``zeta = -sigma / sqrt(sigma^2 + omega^2)`` (``nan`` for ``sigma = omega = 0``)."""
        return _damping_ratio(self.growth_rate, self.frequency)

    def evaluate(self, t: ArrayLike) -> NDArray:
        """The mode's real signal ``a e^{sigma tau} cos(omega tau + phi)``, ``tau = t - t_ref``.

        For a multi-channel identification this is the channel with the largest amplitude scaled to the
        norm over channels, so it is exact only for one channel.
        """
        tau = np.asarray(t, dtype=float) - self.t_ref
        return self.amplitude * np.exp(self.growth_rate * tau) * np.cos(self.frequency * tau + self.phase)


@dataclass(frozen=True)
class Identification:
    """The growth and frequency of a response's dominant oscillatory mode.

    Attributes
    ----------
    growth_rate : float
        ``sigma`` of the chosen mode (1/time unit); its root in ``vstar`` is the flutter point.
    frequency : float
        ``omega`` of the chosen mode (rad per time unit).
    modes : list of Mode
        The significant modes found in the analysed window, largest first.
    method : str
        ``"matrix-pencil"``, ``"matrix-pencil:non-oscillatory"`` (no oscillatory mode was significant,
        the largest real growth rate is reported) or ``"log-decrement"``.
    """

    growth_rate: float
    frequency: float
    modes: list[Mode] = field(default_factory=list)
    method: str = "matrix-pencil"

    @property
    def damping_ratio(self) -> float:
        """``zeta = -sigma / sqrt(sigma^2 + omega^2)`` of the chosen mode."""
        return _damping_ratio(self.growth_rate, self.frequency)


# --------------------------------------------------------------------------------------------------
# input checks and helpers


def _as_samples(t: ArrayLike, y: ArrayLike) -> tuple[NDArray, NDArray, float]:
    """``(t, Yt, dt)`` with ``Yt`` of shape ``(n_channels, n_samples)``, C-contiguous (the reductions and
    FFTs run along contiguous rows); checks the shapes and uniform sampling."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y)
    if not (np.issubdtype(y.dtype, np.floating) or np.issubdtype(y.dtype, np.complexfloating)):
        y = y.astype(float)
    if t.ndim != 1:
        raise AnalysisError(f"t must be one-dimensional, got shape {t.shape}")
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise AnalysisError(f"y must have shape (n_samples,) or (n_samples, n_channels) with "
                            f"n_samples = len(t) = {t.shape[0]}, got {y.shape}")
    n = t.shape[0]
    if n < 4:
        raise AnalysisError(f"need at least 4 samples, got {n}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise AnalysisError("t and y must be finite")
    dt = (t[-1] - t[0]) / (n - 1)
    if not dt > 0:
        raise AnalysisError("t must be increasing")
    grid = t[0] + dt * np.arange(n)
    slack = UNIFORM_RTOL * dt + 4.0 * n * np.finfo(float).eps * np.max(np.abs(t))
    deviation = np.max(np.abs(t - grid))
    if deviation > slack:
        raise AnalysisError(f"sampling is not uniform: t deviates from a grid of step {dt:.6g} by "
                            f"{deviation:.3g} (allowed {slack:.3g}); resample first")
    return t, np.ascontiguousarray(y.T), float(dt)


def _spectrum(Yt: NDArray) -> NDArray:
    """Hann-windowed magnitude spectra of the channels (rows of ``Yt``), each normalised to its peak,
    then the largest over channels; for complex data ordered by ``|frequency|`` from the centre."""
    n = Yt.shape[1]
    X = (Yt - Yt.mean(axis=1, keepdims=True)) * np.hanning(n)
    if np.iscomplexobj(X):
        S = np.fft.fftshift(np.abs(np.fft.fft(X, axis=1)), axes=1)
    else:
        S = np.abs(np.fft.rfft(X, axis=1))
    peak = S.max(axis=1, keepdims=True)
    peak[peak == 0] = 1.0
    return np.maximum.reduce(S / peak, axis=0)


def _highest_frequency(Yt: NDArray) -> float:
    """Highest frequency in the band (cycles per sample) from a quick windowed FFT.

    "In the band" means above both ``BAND_FRACTION`` of the peak and ten times the spectrum's median,
    so that a white-noise floor does not count as signal (a Rayleigh-distributed noise magnitude exceeds
    ten times its median with probability ``exp(-69)``).
    """
    n = Yt.shape[1]
    S = _spectrum(Yt)
    threshold = max(BAND_FRACTION, 10.0 * float(np.median(S)))
    above = np.nonzero(S > threshold)[0]
    if above.size == 0:
        return 0.5
    if np.iscomplexobj(Yt):
        centre = S.size // 2
        k = float(np.max(np.abs(above - centre)))
    else:
        k = float(above[-1])
    return min(0.5, (k + 2.0) / n)  # two bins of margin for the Hann main lobe


def _decimation_factor(Yt: NDArray, max_samples: int | None, min_samples_per_period: float) -> int:
    n = Yt.shape[1]
    if max_samples is None or n <= max_samples:
        return 1
    by_size = math.ceil(n / max_samples)
    f_high = _highest_frequency(Yt)
    by_band = max(1, int(1.0 / (f_high * min_samples_per_period)))
    return max(1, min(by_size, by_band))


def _block_mean(Yt: NDArray, D: int) -> tuple[NDArray, int]:
    """Means of ``D`` consecutive samples (along rows of ``Yt``), the partial block dropped at the start;
    returns ``(means, start)``.

    Block means keep each exponential exact: ``mean_j z^(start + kD + j) = g z^start (z^D)^k`` with
    ``g = (z^D - 1) / (D (z - 1))``; the boxcar also filters noise and high frequencies before the
    ``D``-fold downsampling.
    """
    if D == 1:
        return Yt, 0
    C, n = Yt.shape
    nb = n // D
    start = n - nb * D
    return Yt[:, start:].reshape(C, nb, D).mean(axis=2), start


def _dominant_frequency(Yt: NDArray, dt: float) -> float:
    """Angular frequency of the highest spectral peak (DC excluded), interpolated between bins."""
    n = Yt.shape[1]
    S = _spectrum(Yt.real if np.iscomplexobj(Yt) else Yt)
    S[0] = 0.0
    k = int(np.argmax(S))
    if 0 < k < S.size - 1:
        a, b, c = np.log(S[k - 1:k + 2] + 1e-300)
        den = a - 2 * b + c
        k = k + (0.5 * (a - c) / den if den < 0 else 0.0)
    return 2 * np.pi * max(k, 0.5) / (n * dt)


# --------------------------------------------------------------------------------------------------
# matrix pencil


def matrix_pencil(
    t: ArrayLike,
    y: ArrayLike,
    n_modes: int | None = None,
    tol: float = 1e-6,
    max_modes: int | None = None,
    *,
    noise_factor: float = 8.0,
    max_samples: int | None = 400,
    min_samples_per_period: float = 8.0,
    pencil_fraction: float = 1.0 / 3.0,
) -> list[Mode]:
    """Poles and residues of a sum of damped exponentials by the total-least-squares matrix pencil.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Uniformly spaced sample times (checked; ``AnalysisError``, a ``ValueError``, otherwise).
    y : array_like, shape (n_samples,) or (n_samples, n_channels)
        The signal.  Channels share their poles: their Hankel matrices are stacked.
    n_modes : int, optional
        Model order ``M``: the number of complex exponentials kept, i.e. the state dimension of the
        system seen (2 per real oscillatory mode, 1 per real exponential or constant offset).  By default
        it is the number of singular values above ``tol`` times the largest.
    tol : float
        Relative singular-value threshold for the automatic model order.
    max_modes : int, optional
        Upper bound on the automatic model order.
    noise_factor : float
        The automatic order also drops singular values below ``noise_factor`` times the median of the
        smaller half of them, an estimate of the noise floor (``0`` turns this off).  For white noise the
        largest noise singular value is below 4 times that median in 99 % of draws (below 7 in all 200
        draws of every size tried, down to 12 samples), so 8 keeps noise out and weak modes in.
    max_samples : int or None
        Size limit that keeps the method fast.  Long signals are block-averaged by a factor ``D`` so
        that about ``max_samples`` samples remain, but never so far that the highest frequency in the
        band (from a Hann-windowed FFT) keeps fewer than ``min_samples_per_period`` samples per period.
        If more than ``max_samples`` remain, ``L`` is capped at ``pencil_fraction * max_samples`` and
        only every ``r``-th Hankel row is used, ``r`` such that about ``max_samples`` rows per channel
        remain.  ``None`` uses every sample and row (an SVD of cost ``O(n^3)``).
    min_samples_per_period : float
        See ``max_samples``.
    pencil_fraction : float
        Pencil parameter ``L`` as a fraction of the ``N`` samples used; ``N/3 <= L <= N/2`` filters
        noise best (Hua & Sarkar 1990).

    Returns
    -------
    list of Mode
        Sorted by amplitude, largest first; for real ``y`` each conjugate pair appears once, with
        ``frequency >= 0``; amplitude and phase refer to ``t_ref = t[0]``.

    Notes
    -----
    With ``N`` samples (after decimation) and pencil parameter ``L``, the Hankel matrix of each channel
    ``c`` is ``[Y_c]_{ij} = y_c[i + j]`` (``(N - L) x (L + 1)``).  The channels are stacked, and the
    right singular vectors of the stack span the shared signal subspace, and the total-least-squares
    pencil (Sarkar & Pereira 1995) gives the poles:

    .. math::
        Y = U \\Sigma V^H, \\qquad V' = V[:, 1{:}M], \\qquad
        V_1' = V'[1{:}L, :], \\quad V_2' = V'[2{:}L{+}1, :], \\qquad
        z_m = \\operatorname{eig}\\left(V_1'^{+} V_2'\\right),

    then the residues solve the Vandermonde least-squares problem ``y_c[k] = sum_m R_{mc} z_m^k``
    (columns scaled by their largest entry), and ``s_m = log(z_m) / (D dt)`` on the principal branch.
    Truncating to ``M`` singular values is what filters noise (Hua & Sarkar 1990): without the
    noise-floor rule, 1 % white noise gives dozens of spurious modes, some of them growing, and
    :func:`growth_rate` would pick one.

    Decimation by block means keeps every exponential exact, only rescaling its residue by
    ``g = (z^D - 1) / (D (z - 1))``, ``z = e^{s dt}``, which is divided out, so clean signals are
    recovered to round-off whatever ``D``.  A component above the decimated band would alias onto a
    wrong frequency (still an exponential, so the others are unaffected); the band check prevents it for
    everything above ``BAND_FRACTION`` of the spectral peak.
    """
    t, Yt, dt = _as_samples(t, y)
    return _matrix_pencil(float(t[0]), dt, Yt, n_modes, tol, max_modes, noise_factor, max_samples,
                          min_samples_per_period, pencil_fraction)


def _matrix_pencil(t0: float, dt: float, Yt: NDArray, n_modes: int | None, tol: float,
                   max_modes: int | None, noise_factor: float, max_samples: int | None,
                   min_samples_per_period: float, pencil_fraction: float) -> list[Mode]:
    """:func:`matrix_pencil` on checked samples ``Yt`` (channels in rows) starting at ``t0``."""
    real = not np.iscomplexobj(Yt)
    D = _decimation_factor(Yt, max_samples, min_samples_per_period)
    Yd, start = _block_mean(Yt, D)
    C, N = Yd.shape

    L = int(round(pencil_fraction * N))
    if max_samples is not None:
        L = min(L, max(int(round(pencil_fraction * max_samples)), n_modes or 0))
    L = max(1, min(L, N - 2))
    if n_modes is not None and not (1 <= n_modes <= min(L, N - L)):
        raise AnalysisError(f"n_modes={n_modes} needs 1 <= n_modes <= {min(L, N - L)} with {N} samples "
                            f"used (L={L})")

    # stacked Hankel matrices, [Y_c]_ij = y_c[i + j]  (C (N - L) x (L + 1)); when the band forbids
    # decimating a long record down to max_samples, only every r-th row is kept: each row is still a
    # window of the signal, so the row space, spanned by (z_m^j)_j, and the poles are unchanged
    r = 1 if max_samples is None else max(1, math.ceil((N - L) / max_samples))
    H = np.lib.stride_tricks.sliding_window_view(Yd, L + 1, axis=1)[:, ::r]
    H = H.reshape(C * H.shape[1], L + 1)
    # H = Q R_H and R_H = U S V^H give H's singular values and right vectors; the triangular factor
    # makes the SVD square and small (about twice as fast as an SVD of the tall H)
    _, sv, Vh = np.linalg.svd(np.linalg.qr(H, mode="r") if H.shape[0] > H.shape[1] else H)
    if sv[0] == 0:
        return []
    if n_modes is None:
        floor = tol * sv[0]
        if noise_factor and sv.size >= 8:
            floor = max(floor, noise_factor * float(np.median(sv[sv.size // 2:])))
        M = int(np.count_nonzero(sv > floor))
        M = min(M, L, N - L, max_modes if max_modes is not None else M)
        M = max(M, 1)
    else:
        M = n_modes

    # rows of H lie in the span of the rows of V^H, as do the vectors (z_m^j)_j: the signal subspace
    V = Vh[:M].T                              # (L + 1, M)
    pencil = np.linalg.lstsq(V[:-1], V[1:], rcond=None)[0]
    Z = np.linalg.eigvals(pencil)             # poles at the decimated rate
    Z = Z[Z != 0]
    if Z.size == 0:
        return []
    logZ = np.log(Z.astype(complex))

    # residues from the Vandermonde system, each column scaled by its largest entry
    k = np.arange(N)[:, None]
    shift = np.maximum((N - 1) * logZ.real, 0.0)
    V_dm = np.exp(k * logZ[None, :] - shift[None, :])
    R = np.linalg.lstsq(V_dm, Yd.T.astype(complex), rcond=None)[0]   # (M, C)
    with np.errstate(over="ignore", under="ignore"):
        R = R * np.exp(-shift)[:, None]

    s = logZ / (D * dt)
    # undo block averaging: R_dec = R z^start g, g = expm1(s D dt) / (D expm1(s dt))
    sdt = s * dt
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        g = np.where(sdt == 0, 1.0, np.expm1(sdt * D) / (D * np.expm1(sdt)))
        R = R / (g * np.exp(sdt * start))[:, None]

    modes = []
    for m in range(Z.size):
        if real and Z[m].imag < 0:
            continue
        pair = 2.0 if (real and Z[m].imag > 0) else 1.0
        r = R[m]
        if not np.all(np.isfinite(r)):
            continue
        c = int(np.argmax(np.abs(r)))
        modes.append(Mode(growth_rate=float(s[m].real), frequency=float(s[m].imag),
                          amplitude=float(pair * np.linalg.norm(r)), phase=float(np.angle(r[c])),
                          t_ref=t0))
    modes.sort(key=lambda mode: -mode.amplitude)
    return modes
