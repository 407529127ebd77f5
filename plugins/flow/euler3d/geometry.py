"""The AGARD 445.6 wing: the NACA 65A004 section and the planform.

Section
-------
The NACA 65A004 half-thickness from its table (AGARD R-765, Yates 1987; the same ordinates as the
case's data README), ``y/c`` at ``x/c``.  The 65A series has no closed formula, so the table is
interpolated by a monotone cubic (Fritsch & Carlson, SIAM J. Numer. Anal. 17(2), 1980; scipy's
``PchipInterpolator``) in :math:`u = \\sqrt{x/c}`: near a round leading edge
:math:`y_t \\approx \\sqrt{2 r_{LE} x}`, which is smooth (linear) in ``u``, and a monotone
interpolant adds no wiggles between the nodes.  The tabulated 0.009 % trailing-edge half-thickness
is removed by a linear ramp, so that the section closes.

Planform
--------
Weakened model 3 (Yates, NASA TM-100492, 1987): root chord 0.5587 m, tip chord 0.3686 m, semispan
0.762 m, quarter-chord sweep 45 degrees, streamwise sections, no twist, no dihedral.  Axes: ``x``
streamwise from the root's leading edge, ``y`` spanwise from the root, ``z`` up.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator

__all__ = ["AGARD_445_6", "NACA65A004_TABLE", "Planform", "half_thickness"]

# NACA 65A004 half-thickness, AGARD R-765 (y/c at x/c).
NACA65A004_TABLE = np.array([
    [0.0, 0.0], [0.005, 0.00304], [0.0075, 0.00368], [0.0125, 0.00469], [0.025, 0.00647],
    [0.05, 0.00875], [0.075, 0.01059], [0.10, 0.01213], [0.15, 0.01459], [0.20, 0.01645],
    [0.25, 0.01788], [0.30, 0.01892], [0.35, 0.01962], [0.40, 0.01997], [0.45, 0.01996],
    [0.50, 0.01954], [0.55, 0.01868], [0.60, 0.01743], [0.65, 0.01586], [0.70, 0.01402],
    [0.75, 0.01195], [0.80, 0.00967], [0.85, 0.00729], [0.90, 0.00490], [0.95, 0.00250],
    [1.00, 0.00009],
])
_TE_HALF_THICKNESS = NACA65A004_TABLE[-1, 1]


@lru_cache(maxsize=2)
def _interpolant(closed: bool) -> PchipInterpolator:
    x, y = NACA65A004_TABLE.T
    if closed:
        y = y - _TE_HALF_THICKNESS * x
    return PchipInterpolator(np.sqrt(x), y)


def half_thickness(x: NDArray, closed: bool = True) -> NDArray:
    """NACA 65A004 half-thickness ``y_t / c`` at ``x / c`` (clipped to [0, 1]).

    Parameters
    ----------
    x : array_like
        Chordwise positions, chords from the leading edge.
    closed : bool
        Remove the tabulated trailing-edge half-thickness (0.009 %) by a linear ramp (default), or
        reproduce the table as printed.

    Notes
    -----
    .. math::
        y_t(x) = P\\left(\\sqrt{x}\\right) - y_{TE}\\, x

    with ``P`` the monotone piecewise-cubic Hermite interpolant of the table's
    ``(sqrt(x_n), y_n - y_TE x_n)`` (``y_TE`` = 0 where ``closed`` is false).  The closed section's
    maximum is 3.987 % thick at the 0.40 node (3.994 % open); its leading edge grows as
    ``0.0452 sqrt(x)`` below ``x = 1e-6``, a radius ``r_LE = 0.0452^2 / 2 = 0.102 % c``, the 65A004's
    published leading-edge radius.
    """
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    # the cubic's rounding leaves -3e-20 at the closed trailing edge: a thickness is never negative
    return np.maximum(_interpolant(bool(closed))(np.sqrt(x)), 0.0)


@dataclass(frozen=True)
class Planform:
    """A straight-tapered swept wing with streamwise sections (lengths in any one unit).

    Attributes
    ----------
    root_chord, tip_chord, semispan : float
        Streamwise chords at the root (``y = 0``) and the tip (``y = semispan``).
    sweep_quarter_chord_deg : float
        Sweep of the quarter-chord line.
    """

    root_chord: float
    tip_chord: float
    semispan: float
    sweep_quarter_chord_deg: float

    @property
    def taper(self) -> float:
        """``c_t / c_r``."""
        return self.tip_chord / self.root_chord

    @property
    def tan_sweep_le(self) -> float:
        """Tangent of the leading-edge sweep.

        Notes
        -----
        With the quarter-chord line at :math:`x_{c/4}(y) = c_r/4 + y \\tan\\Lambda_{c/4}` and
        :math:`c(y) = c_r - (c_r - c_t) y / b`, :math:`x_{LE} = x_{c/4} - c/4`, so

        .. math:: \\tan\\Lambda_{LE} = \\tan\\Lambda_{c/4} + \\frac{c_r - c_t}{4 b}
        """
        return np.tan(np.radians(self.sweep_quarter_chord_deg)) + (self.root_chord - self.tip_chord) / (4 * self.semispan)

    @property
    def sweep_le_deg(self) -> float:
        """Leading-edge sweep, degrees (46.73 for AGARD 445.6)."""
        return float(np.degrees(np.arctan(self.tan_sweep_le)))

    def chord(self, y: NDArray) -> NDArray:
        """Local chord at span station ``y`` (clipped to the wing)."""
        eta = np.clip(np.asarray(y, dtype=float) / self.semispan, 0.0, 1.0)
        return self.root_chord + (self.tip_chord - self.root_chord) * eta

    def x_le(self, y: NDArray) -> NDArray:
        """Streamwise position of the leading edge at ``y`` (clipped to the wing; root at 0)."""
        return np.clip(np.asarray(y, dtype=float), 0.0, self.semispan) * self.tan_sweep_le

    def volume_frustum(self) -> float:
        """Volume of the conical frustum whose bases are discs on the root and tip chords.

        Notes
        -----
        .. math:: V = \\frac{\\pi b}{12}\\left(c_r^2 + c_r c_t + c_t^2\\right)

        the mass ratio's reference volume (Yates 1987: 0.13044 m^3 for the weakened model).
        """
        cr, ct = self.root_chord, self.tip_chord
        return float(np.pi * self.semispan / 12.0 * (cr * cr + cr * ct + ct * ct))

    def scaled(self, factor: float) -> "Planform":
        """The same planform with every length multiplied by ``factor``."""
        return Planform(self.root_chord * factor, self.tip_chord * factor, self.semispan * factor,
                        self.sweep_quarter_chord_deg)

    def in_root_chords(self) -> "Planform":
        """The planform with lengths in root chords (the grid's unit)."""
        return self.scaled(1.0 / self.root_chord)

    def surface_z(self, x: NDArray, y: NDArray) -> NDArray:
        """Upper-surface height ``z = c(y) y_t((x - x_LE)/c)`` at planform points (0 off the wing)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        c = self.chord(y)
        xi = (x - self.x_le(y)) / c
        on = (xi >= 0.0) & (xi <= 1.0) & (y >= 0.0) & (y <= self.semispan)
        return np.where(on, c * half_thickness(xi), 0.0)


# Weakened model 3, metres (Yates, NASA TM-100492, 1987).
AGARD_445_6 = Planform(root_chord=0.5587, tip_chord=0.3686, semispan=0.762, sweep_quarter_chord_deg=45.0)
