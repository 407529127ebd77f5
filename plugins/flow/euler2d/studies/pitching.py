"""Forced pitching of an airfoil on ``euler2d`` and its linear reference.

:func:`forced_pitching` imposes a sinusoidal pitch through the flow solver's interface and takes the
first harmonics (:func:`first_harmonic`) of the lift and moment over the last cycles;
:func:`theodorsen_pitching` is the incompressible flat plate's answer to the same motion.  The AGARD
CT5 study (:mod:`.ct5`) and the dual-time tests use them.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["CT5", "ForcedPitching", "PitchingResult", "first_harmonic", "forced_pitching", "pitching_settings",
           "theodorsen_pitching"]


@dataclass(frozen=True)
class ForcedPitching:
    """A forced pitching oscillation of an airfoil about ``x/c = (1 + a)/2``,
    :math:`\\alpha(t) = \\alpha_0 + \\alpha_1 \\sin \\omega t` with :math:`k = \\omega c / (2 U)`."""

    name: str
    airfoil: str
    mach: float
    alpha0_deg: float
    alpha1_deg: float
    k: float
    a: float = -0.5  # pivot, semi-chords from mid-chord (-0.5: the quarter chord)
    source: str = ""

    def motion(self) -> dict:
        """What determines a run of this motion (its name and source do not)."""
        return {k: v for k, v in asdict(self).items() if k not in ("name", "source")}


CT5 = ForcedPitching(
    name="agard-ct5", airfoil="naca0012", mach=0.755, alpha0_deg=0.016, alpha1_deg=2.51, k=0.0814,
    source="AGARD CT5: Landon, AGARD-R-702 (1982), data set 3; Davis, AGARD-R-702; NACA 0012 about x/c = 0.25")


@dataclass
class PitchingResult:
    """Time history of a forced pitching run and the first harmonics of its last cycle.

    ``cl1`` and ``cm1`` are complex first harmonics per radian of pitch, relative to the motion:
    :math:`c_l(t) - \\bar c_l \\approx \\mathrm{Re}(c_{l,1} \\alpha_1 e^{i \\omega t})` for
    :math:`\\alpha - \\alpha_0 = \\mathrm{Re}(\\alpha_1 e^{i \\omega t})` (a positive phase leads the
    motion); ``cm`` is nose-up about the pivot.
    """

    motion: ForcedPitching
    t: np.ndarray  # flow time, chords per free-stream speed
    alpha: np.ndarray  # pitch about alpha0, radians
    cl: np.ndarray
    cm: np.ndarray
    cl1: complex
    cm1: complex
    cl_mean: float
    cm_mean: float
    cl1_previous: complex | None  # the same harmonics of the cycle before the last (periodicity check)
    cm1_previous: complex | None
    steps_per_cycle: int
    cycles: int
    pseudo_per_step: float
    wall_time_s: float
    settings: dict = field(default_factory=dict)

    _COMPLEX = ("cl1", "cm1", "cl1_previous", "cm1_previous")
    _SERIES = ("t", "alpha", "cl", "cm")

    def as_dict(self) -> dict:
        """A JSON record: the series as lists, each complex harmonic as ``[real, imag]``."""
        d = {k: v for k, v in vars(self).items() if k != "motion"}
        d.update({k: [float(x) for x in d[k]] for k in self._SERIES})
        d.update({k: None if d[k] is None else [d[k].real, d[k].imag] for k in self._COMPLEX})
        return dict(d, cl_mean=float(self.cl_mean), cm_mean=float(self.cm_mean), steps_per_cycle=int(self.steps_per_cycle),
                    cycles=int(self.cycles), pseudo_per_step=float(self.pseudo_per_step),
                    wall_time_s=float(self.wall_time_s))

    @classmethod
    def from_dict(cls, motion: ForcedPitching, d: dict) -> "PitchingResult":
        """The inverse of :meth:`as_dict`."""
        names = set(cls.__dataclass_fields__) - {"motion"}
        kw = {k: d[k] for k in names if k in d}
        kw.update({k: np.asarray(d[k], dtype=float) for k in cls._SERIES})
        kw.update({k: None if d.get(k) is None else complex(*d[k]) for k in cls._COMPLEX})
        return cls(motion=motion, **kw)


def pitching_settings(motion: ForcedPitching, settings: dict | None = None) -> dict:
    """Every ``euler2d`` setting of a run of ``motion`` (its defaults, then ``settings``; the motion's
    mean angle wins) as a unit's configuration keeps them (:func:`benchsuite.api.stored_settings`:
    those added after stored results leave it at their defaults)."""
    from benchsuite.api import keyed_settings
    from benchsuite_plugins.flow.euler2d.solver import Euler2D

    return keyed_settings("euler2d", Euler2D.settings_spec, {**(settings or {}), "alpha0": motion.alpha0_deg})


def first_harmonic(t, y, omega: float) -> complex:
    """Complex first-harmonic amplitude of ``y(t)`` sampled over whole periods: ``y ~ Re(Y e^{i omega t})``.

    Notes
    -----
    The Fourier coefficient over whole periods, :math:`Y = \\tfrac{2}{n} \\sum_k y(t_k) e^{-i \\omega t_k}`.
    """
    return complex(2.0 * np.mean(np.asarray(y) * np.exp(-1j * omega * np.asarray(t))))


def forced_pitching(motion: ForcedPitching, steps_per_cycle: int = 48, cycles: int = 3,
                    settings: dict | None = None, progress=None) -> PitchingResult:
    """Run ``euler2d`` through ``cycles`` cycles of a forced pitching motion from its steady state at
    ``alpha0`` and take the first harmonics of the last cycle.

    The pitch is imposed through the flow solver's interface (``advance(q, qdot)`` with the plunge
    zero); with :math:`V^* = 2` and :math:`\\mu = 1` the structural time :math:`\\omega_\\alpha t` is the flow
    time :math:`t U / c`, so ``dt`` is in chords per free-stream speed.  ``progress(cycle, cycles)``
    is called after each cycle.
    """
    from benchsuite.api import Case, RunSetup
    from benchsuite.structure import typical_section
    from benchsuite_plugins.flow.euler2d.solver import Euler2D

    settings = dict(settings or {})
    s = Euler2D(**{**settings, "alpha0": motion.alpha0_deg})  # the motion's mean angle wins
    s.setup_section(motion.airfoil, motion.mach, a=motion.a)
    case = Case(name=motion.name, structure=dict(kind="typical-section", a=motion.a, x_alpha=0.0, r_alpha2=0.25,
                                                 omega_ratio=1.0, mu=1.0),
                mach=motion.mach, default_solver="euler2d", vstar=2.0, airfoil=motion.airfoil)
    st = typical_section(motion.a, 0.0, 0.25, 1.0, 1.0)
    omega = 2.0 * motion.k
    amp = math.radians(motion.alpha1_deg)
    dt = 2.0 * math.pi / omega / steps_per_cycle
    t0 = time.perf_counter()
    s.start(RunSetup(case=case, structure=st, vstar=2.0, dt=dt, q0=np.zeros(2),
                     qdot0=np.array([0.0, amp * omega])))
    n = steps_per_cycle * cycles
    t, al, cl, cm = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        tau = (k + 1) * dt
        al[k] = amp * math.sin(omega * tau)
        s.advance(np.array([0.0, al[k]]), np.array([0.0, amp * omega * math.cos(omega * tau)]))
        c = s.coefficients()
        t[k], cl[k], cm[k] = tau, c["cl"], c["cm"]
        if progress is not None and (k + 1) % steps_per_cycle == 0:
            progress((k + 1) // steps_per_cycle, cycles)

    def harmonics(c):
        cyc = slice((c - 1) * steps_per_cycle, c * steps_per_cycle)
        A = first_harmonic(t[cyc], al[cyc], omega)  # amp e^{-i pi/2}: the motion's own phase
        return first_harmonic(t[cyc], cl[cyc], omega) / A, first_harmonic(t[cyc], cm[cyc], omega) / A

    last = slice(n - steps_per_cycle, n)
    cl1, cm1 = harmonics(cycles)
    cl1p, cm1p = harmonics(cycles - 1) if cycles > 1 else (None, None)
    return PitchingResult(
        motion=motion, t=t, alpha=al, cl=cl, cm=cm, cl1=cl1, cm1=cm1, cl1_previous=cl1p, cm1_previous=cm1p,
        cl_mean=float(cl[last].mean()), cm_mean=float(cm[last].mean()), steps_per_cycle=steps_per_cycle,
        cycles=cycles, pseudo_per_step=s.counters.pseudo_iterations / max(1, s.counters.fluid_solves),
        wall_time_s=time.perf_counter() - t0, settings=dict(s.settings))


def theodorsen_pitching(k: float, a: float) -> tuple[complex, complex]:
    """Incompressible flat-plate lift and moment (about the pivot, nose-up) per radian of pitch about
    ``a``, first harmonics relative to the motion.

    Notes
    -----
    Theodorsen (1935); Bisplinghoff, Ashley & Halfman, *Aeroelasticity*, 1955, sec. 5-6, with :math:`h = 0`:

    .. math::
        c_l / \\alpha = \\pi (i k + k^2 a) + 2 \\pi C(k) \\left[1 + i k (\\tfrac12 - a)\\right],

        c_m / \\alpha = \\tfrac{\\pi}{2} \\left[k^2 (\\tfrac18 + a^2) - i k (\\tfrac12 - a)\\right]
            + \\pi (a + \\tfrac12) C(k) \\left[1 + i k (\\tfrac12 - a)\\right]

    (:math:`c_l = L / (q c)`, :math:`c_m = M_a / (q c^2)`, :math:`k = \\omega b / U`), with the exact
    :math:`C(k) = H_1^{(2)}(k) / (H_1^{(2)}(k) + i H_0^{(2)}(k))`.  About the quarter chord
    (:math:`a = -1/2`) the circulatory moment vanishes: :math:`c_m / \\alpha = \\tfrac{\\pi}{2} (\\tfrac38 k^2 - i k)`.
    """
    from scipy.special import hankel2

    Ck = complex(hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k)))
    lift = np.pi * (1j * k + k * k * a) + 2.0 * np.pi * Ck * (1.0 + 1j * k * (0.5 - a))
    # moment about the pivot (nose-up), per unit q c^2: Theodorsen's M_a / (2 rho U^2 b^2)
    moment = (0.5 * np.pi * (k * k * (0.125 + a * a) - 1j * k * (0.5 - a))
              + np.pi * (a + 0.5) * Ck * (1.0 + 1j * k * (0.5 - a)))
    return complex(lift), complex(moment)
