"""From a modal wing case's constants to the flow's scales, the forces' factor and dimensional flutter points.

A modal case (``[structure] kind = "modal"``) of a wing carries, beside its modal masses and
stiffnesses: ``semichord`` ``b_s`` (m) and ``omega_ref`` of the flutter speed index
:math:`V^* = U / (b_s \\omega_{ref} \\sqrt{\\mu})`; ``mass`` ``m`` (kg) and ``mass_volume`` ``V``
(m^3) of the mass ratio :math:`\\mu = m / (\\rho V)`; ``modal_mass``, the wing mass its modal
masses imply; ``length_unit`` ``L`` (m), the unit of the grid and of the mode shapes on it.  Nothing
here is special to one wing.

Density basis
-------------
Where the modal model is lighter than the test article (``modal_mass < mass``), the forces are
computed with one of (the setting ``density_basis``):

``equivalent``
    :math:`\\rho_{eq} = \\rho\\, m_{modal} / m`: the modal model sees the experiment's mass ratio,
    :math:`m_{modal} / (\\rho_{eq} V) = \\mu` (the default of the ``agard445.6`` case).
``test``
    the test density :math:`\\rho = m / (\\mu V)` with the modal masses as they are (the modal model
    then sees the mass ratio :math:`\\mu\\, m_{modal} / m`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchsuite.api import BenchsuiteError, Setting

__all__ = ["DENSITY_BASES", "DENSITY_SETTING", "WingScaling"]

DENSITY_BASES = ("equivalent", "test")
DENSITY_SETTING = Setting("equivalent", "air density of the forces: 'equivalent' (rho m_modal / m, the experiment's "
                          "mass ratio for the modal model) or 'test' (rho = m / (mu V) with the modal masses as they are)",
                          choices=DENSITY_BASES)
_KEYS = ("semichord", "length_unit", "mass", "mass_volume", "modal_mass")


@dataclass(frozen=True)
class WingScaling:
    """The scales of a modal wing case (see the module notes); SI units.

    Attributes
    ----------
    semichord, length_unit, omega_ref, mu, mass, mass_volume, modal_mass : float
        The case's constants (``mu`` its default mass ratio).
    first_modal_mass : float
        ``m_1`` (kg m^2 for mode shapes in metres): the framework's modal structure divides by
        ``m_1 omega_ref^2``.
    density_basis : str
        ``equivalent`` or ``test``.
    """

    semichord: float
    length_unit: float
    omega_ref: float
    mu: float
    mass: float
    mass_volume: float
    modal_mass: float
    first_modal_mass: float
    density_basis: str = "equivalent"

    @classmethod
    def from_structure(cls, structure, density_basis: str = "equivalent") -> "WingScaling":
        """Read the constants from a modal :class:`~benchsuite.structure.Structure`'s ``params``."""
        p = structure.params
        missing = [k for k in _KEYS if k not in p]
        if structure.kind != "modal" or missing:
            raise BenchsuiteError(f"wing scaling: a modal structure with {', '.join(_KEYS)} is needed"
                                  + (f" (lacks {missing[0]!r})" if missing else f" (got kind {structure.kind!r})"))
        if density_basis not in DENSITY_BASES:
            raise BenchsuiteError(f"wing scaling: density_basis {density_basis!r} is not one of {list(DENSITY_BASES)}")
        return cls(semichord=float(p["semichord"]), length_unit=float(p["length_unit"]),
                   omega_ref=float(p["omega_ref"]), mu=float(structure.mu), mass=float(p["mass"]),
                   mass_volume=float(p["mass_volume"]), modal_mass=float(p["modal_mass"]),
                   first_modal_mass=float(p["generalized_masses"][0]), density_basis=density_basis)

    def test_density(self, mu: float | None = None) -> float:
        """:math:`\\rho = m / (\\mu V)`, kg/m^3 (the experiment's air density at ``mu``)."""
        return self.mass / ((self.mu if mu is None else mu) * self.mass_volume)

    def force_density(self, mu: float | None = None) -> float:
        """The density the generalised forces are computed with (the density basis), kg/m^3."""
        rho = self.test_density(mu)
        return rho * self.modal_mass / self.mass if self.density_basis == "equivalent" else rho

    def speed(self, vstar: float, mu: float | None = None) -> float:
        """Free-stream speed :math:`U = V^* b_s \\omega_{ref} \\sqrt{\\mu}`, m/s."""
        return float(vstar * self.semichord * self.omega_ref * np.sqrt(self.mu if mu is None else mu))

    def speed_ratio(self, vstar: float, mu: float | None = None) -> float:
        """:math:`U / (L \\omega_{ref})`: grid lengths the free stream travels in unit structural time
        ``tau = omega_ref t`` (the flow's convective time is this times ``tau``)."""
        return self.speed(vstar, mu) / (self.length_unit * self.omega_ref)

    def force_scale(self, vstar: float, mu: float | None = None) -> float:
        """Factor from the flow's generalised-force coefficients to the structure's forces.

        Notes
        -----
        With the mode shapes in grid units, :math:`\\hat\\phi_i = \\phi_i / L`, and
        :math:`C_i = \\oint (p - p_\\infty) / q_\\infty\\; \\hat\\phi_i \\cdot n\\, d\\hat S` over the
        wall in grid units, :math:`F_i = q_\\infty L^3 C_i`, and the modal structure's nondimensional
        force is

        .. math::
            \\frac{F_i}{m_1 \\omega_{ref}^2}
            = \\frac{\\rho_f U^2 L^3}{2 m_1 \\omega_{ref}^2} C_i
            = \\frac{\\rho_f \\mu V^{*2} b_s^2 L^3}{2 m_1} C_i

        with :math:`\\rho_f` the :meth:`force_density`.
        """
        mu = self.mu if mu is None else mu
        return float(0.5 * self.force_density(mu) * mu * vstar**2 * self.semichord**2 * self.length_unit**3
                     / self.first_modal_mass)

    def dimensional_flutter(self, vstar: float, frequency_ratio: float, mu: float | None = None) -> dict[str, float]:
        """A flutter point ``(V*_f, omega_f / omega_ref)`` at ``mu`` in dimensional terms.

        Returns
        -------
        dict
            ``speed_m_s`` (:math:`U_f = V^*_f b_s \\omega_{ref} \\sqrt\\mu`), ``frequency_hz``
            (:math:`f_f = (\\omega_f/\\omega_{ref})\\, \\omega_{ref} / 2\\pi`), ``density_kg_m3`` (the
            test density ``m / (mu V)``), ``force_density_kg_m3`` (the density basis's),
            ``dynamic_pressure_pa`` (:math:`\\rho U_f^2 / 2` at the test density).
        """
        mu = self.mu if mu is None else mu
        U = self.speed(vstar, mu)
        rho = self.test_density(mu)
        return dict(speed_m_s=U, frequency_hz=float(frequency_ratio * self.omega_ref / (2 * np.pi)),
                    density_kg_m3=rho, force_density_kg_m3=self.force_density(mu),
                    dynamic_pressure_pa=0.5 * rho * U * U)
