"""Point-wise physics of the 3-D Euler equations on a moving, deforming grid, as Taichi functions.

Equations
---------
The integral (arbitrary Lagrangian-Eulerian) form of :mod:`benchsuite_plugins.flow.euler2d.physics`
in three dimensions (Blazek, *Computational Fluid Dynamics: Principles and Applications*, 2nd ed.
2005, eqn 2.19 and sec. 2.3): for a control volume :math:`\\Omega(t)` whose faces move with
:math:`\\mathbf{v}_g`,

.. math::
    \\frac{d}{dt} \\int_{\\Omega} U \\, d\\Omega
    + \\oint_{\\partial\\Omega} \\left[ F(U) \\cdot \\mathbf{n}
    - U \\, (\\mathbf{v}_g \\cdot \\mathbf{n}) \\right] dS = 0,
    \\qquad U = (\\rho, \\rho u, \\rho v, \\rho w, \\rho E)^T,

and through a face of scaled normal :math:`\\mathbf{S}` and swept-volume rate :math:`V_g` (the
volume the face sweeps per unit time, :math:`\\int \\mathbf{v}_g \\cdot d\\mathbf{S}`; the kernels
compute it from node positions so that the geometric conservation law holds, see
:mod:`~benchsuite_plugins.flow.euler3d.kernels`) the flux is

.. math::
    H(U; \\mathbf{S}, V_g) = U \\, (\\mathbf{u} \\cdot \\mathbf{S} - V_g)
    + \\left(0, \\; p \\mathbf{S}, \\; p \\, \\mathbf{u} \\cdot \\mathbf{S}\\right)^T,
    \\qquad p = (\\gamma - 1) \\left(\\rho E - \\tfrac12 \\rho |\\mathbf{u}|^2\\right),

(the energy flux :math:`(\\rho E + p) \\mathbf{u} \\cdot \\mathbf{S} - \\rho E V_g`: the pressure work on
the moving face is in the first term's :math:`- \\rho E V_g` plus :math:`p \\, \\mathbf{u} \\cdot \\mathbf{S}`).

Nondimensionalisation
---------------------
As :mod:`euler2d <benchsuite_plugins.flow.euler2d.physics>`: lengths in a reference length (the
root chord, say), density in :math:`\\rho_\\infty`, velocity in :math:`U_\\infty`; the free stream is
:math:`\\rho_\\infty = 1`, :math:`|\\mathbf{u}_\\infty| = 1`, :math:`p_\\infty = 1/(\\gamma M_\\infty^2)`,
:math:`a_\\infty = 1/M_\\infty`.  Axes: ``x`` streamwise, ``y`` spanwise (the symmetry plane is
``y = 0``), ``z`` up; the free stream at angle of attack :math:`\\alpha` and sideslip :math:`\\beta` is
:math:`\\mathbf{u}_\\infty = (\\cos\\alpha \\cos\\beta, \\sin\\beta, \\sin\\alpha \\cos\\beta)`
(:func:`freestream`; with the symmetry plane, :math:`\\beta = 0`).

Far field
---------
The characteristic (Riemann-invariant) boundary state of euler2d (Blazek sec. 8.4; Jameson,
Schmidt & Turkel, AIAA 81-1259), with the tangential velocity a 3-vector: with outward unit normal
:math:`\\mathbf{n}` and grid normal speed :math:`v_n = V_g / |\\mathbf{S}|`,

.. math::
    R^\\pm = \\mathbf{u} \\cdot \\mathbf{n} \\pm \\frac{2 a}{\\gamma - 1}, \\qquad
    u_{n,b} = \\tfrac12 (R^+_{int} + R^-_\\infty), \\qquad
    a_b = \\tfrac{\\gamma - 1}{4} (R^+_{int} - R^-_\\infty),
    \\qquad \\mathbf{u}_b = \\mathbf{u}_{ref} + (u_{n,b} - \\mathbf{u}_{ref} \\cdot \\mathbf{n}) \\mathbf{n},

with entropy :math:`p/\\rho^\\gamma` and :math:`\\mathbf{u}_{ref}` from the free stream where the flow
enters (:math:`u_{n,b} - v_n < 0`) and from the interior where it leaves; supersonic inflow takes
the free stream, supersonic outflow the interior.
"""


import math

import numpy as np
import taichi as ti

# dimension-independent, shared with the 2-D solver (to move to a common ``flow/fv`` package)
from benchsuite_plugins.flow.fv.jst import GAMMA, pressure_sensor

__all__ = ["GAMMA", "ale_flux", "conserved", "farfield_state", "freestream", "mirror_y", "pressure_sensor",
           "primitive", "vec3", "vec5"]

vec3 = ti.types.vector(3, ti.f64)
vec5 = ti.types.vector(5, ti.f64)


def freestream(mach: float, alpha: float, beta: float = 0.0) -> np.ndarray:
    """Primitive free stream ``(rho, u, v, w, p)`` at Mach ``mach``, angle of attack ``alpha`` and
    sideslip ``beta`` (radians; module notes)."""
    if not mach > 0.0:
        raise ValueError(f"euler3d: free-stream Mach number must be positive, got {mach!r}")
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    return np.array([1.0, ca * cb, sb, sa * cb, 1.0 / (GAMMA * mach**2)])


@ti.func
def primitive(U: vec5) -> vec5:
    """``(u, v, w, p, a)`` of a conserved state ``(rho, rho u, rho v, rho w, rho E)``."""
    ir = 1.0 / U[0]
    u = U[1] * ir
    v = U[2] * ir
    w = U[3] * ir
    p = (GAMMA - 1.0) * (U[4] - 0.5 * (U[1] * u + U[2] * v + U[3] * w))
    return vec5(u, v, w, p, ti.sqrt(GAMMA * ti.abs(p) * ir))


@ti.func
def conserved(rho: ti.f64, u: ti.f64, v: ti.f64, w: ti.f64, p: ti.f64) -> vec5:
    """``(rho, rho u, rho v, rho w, rho E)`` from primitive variables."""
    return vec5(rho, rho * u, rho * v, rho * w, p / (GAMMA - 1.0) + 0.5 * rho * (u * u + v * v + w * w))


@ti.func
def mirror_y(U: vec5) -> vec5:
    """The mirror image of a state in the plane ``y = 0``: ``rho v`` changes sign."""
    return vec5(U[0], U[1], -U[2], U[3], U[4])


@ti.func
def ale_flux(U: vec5, W: vec5, S: vec3, Vg: ti.f64) -> vec5:
    """Convective flux :math:`H(U; \\mathbf{S}, V_g)` through a moving face (module notes)."""
    qs = W[0] * S[0] + W[1] * S[1] + W[2] * S[2]
    rel = qs - Vg
    p = W[3]
    return vec5(U[0] * rel, U[1] * rel + p * S[0], U[2] * rel + p * S[1], U[3] * rel + p * S[2], U[4] * rel + p * qs)


@ti.func
def farfield_state(U: vec5, W: vec5, S: vec3, L: ti.f64, Vg: ti.f64, Winf: vec5) -> vec5:
    """Boundary state of the characteristic far field (module notes).

    ``U, W`` interior conserved and primitive states, ``S`` outward scaled normal of length ``L``,
    ``Vg`` swept-volume rate, ``Winf`` free stream ``(rho, u, v, w, p)``.
    """
    n = S / L
    vn = Vg / L
    qn_i = W[0] * n[0] + W[1] * n[1] + W[2] * n[2]
    a_i = W[4]
    a_inf = ti.sqrt(GAMMA * Winf[4] / Winf[0])
    qn_inf = Winf[1] * n[0] + Winf[2] * n[1] + Winf[3] * n[2]
    Rp = qn_i + 2.0 * a_i / (GAMMA - 1.0)
    Rm = qn_inf - 2.0 * a_inf / (GAMMA - 1.0)
    Ub = vec5(0.0)
    if qn_inf - vn <= -a_inf:  # supersonic inflow: all from the free stream
        Ub = conserved(Winf[0], Winf[1], Winf[2], Winf[3], Winf[4])
    elif qn_i - vn >= a_i:  # supersonic outflow: all from the interior
        Ub = U
    else:
        qn_b = 0.5 * (Rp + Rm)
        a_b = 0.25 * (GAMMA - 1.0) * (Rp - Rm)
        s = 0.0
        ub = vec3(0.0)
        if qn_b - vn < 0.0:  # inflow
            s = Winf[4] / ti.pow(Winf[0], GAMMA)
            ub = vec3(Winf[1], Winf[2], Winf[3]) + (qn_b - qn_inf) * n
        else:  # outflow
            s = W[3] / ti.pow(U[0], GAMMA)
            ub = vec3(W[0], W[1], W[2]) + (qn_b - qn_i) * n
        rho_b = ti.pow(a_b * a_b / (GAMMA * s), 1.0 / (GAMMA - 1.0))
        p_b = rho_b * a_b * a_b / GAMMA
        Ub = conserved(rho_b, ub[0], ub[1], ub[2], p_b)
    return Ub
