"""Point-wise physics of the 2-D Euler equations on a moving mesh, as Taichi functions.

Equations
---------
Integral form on a control volume :math:`\\Omega(t)` whose boundary moves with velocity
:math:`\\mathbf{v}_g` (arbitrary Lagrangian-Eulerian form; Blazek, *Computational Fluid Dynamics:
Principles and Applications*, 2nd ed. 2005, eqn 2.19 and sec. 2.3):

.. math::
    \\frac{\\partial}{\\partial t} \\int_\\Omega U \\, d\\Omega
    + \\oint_{\\partial\\Omega} \\left[ F(U) \\cdot \\mathbf{n} - U \\, (\\mathbf{v}_g \\cdot \\mathbf{n}) \\right] dS = 0,
    \\qquad U = (\\rho, \\rho u, \\rho v, \\rho E)^T

so that the convective flux through a face of scaled normal :math:`\\mathbf{S}` with swept normal
velocity :math:`V_g = \\mathbf{v}_g \\cdot \\mathbf{S}` is

.. math::
    H(U; \\mathbf{S}, V_g) = U \\, (\\mathbf{u} \\cdot \\mathbf{S} - V_g)
    + \\left(0, \\; p S_x, \\; p S_y, \\; p \\, \\mathbf{u} \\cdot \\mathbf{S}\\right)^T,
    \\qquad p = (\\gamma - 1) \\left(\\rho E - \\tfrac12 \\rho |\\mathbf{u}|^2\\right).

Nondimensionalisation
---------------------
Lengths in chords ``c``, density in :math:`\\rho_\\infty`, velocity in :math:`U_\\infty`, so that the
free stream is :math:`\\rho_\\infty = 1`, :math:`|\\mathbf{u}_\\infty| = 1`,
:math:`p_\\infty = 1/(\\gamma M_\\infty^2)`, :math:`a_\\infty = 1/M_\\infty`, and time is in units of
:math:`c / U_\\infty`; the dynamic pressure is :math:`q_\\infty = 1/2`.

Far field
---------
Characteristic (Riemann-invariant) conditions for the locally one-dimensional flow normal to the
boundary (Blazek sec. 8.4; Jameson, Schmidt & Turkel, AIAA 81-1259): with outward unit normal
:math:`\\mathbf{n}` and grid normal speed :math:`v_n`,

.. math::
    R^\\pm = \\mathbf{u} \\cdot \\mathbf{n} \\pm \\frac{2 a}{\\gamma - 1}, \\qquad
    u_{n,b} = \\tfrac12 (R^+_{int} + R^-_\\infty), \\qquad
    a_b = \\tfrac{\\gamma - 1}{4} (R^+_{int} - R^-_\\infty),

with entropy :math:`p/\\rho^\\gamma` and tangential velocity taken from the free stream where the flow
enters (:math:`u_{n,b} - v_n < 0`) and from the interior where it leaves.
"""



import taichi as ti

from benchsuite_plugins.flow.fv.jst import GAMMA, pressure_sensor  # noqa: F401 - both solvers'

vec2 = ti.types.vector(2, ti.f64)
vec4 = ti.types.vector(4, ti.f64)


@ti.func
def primitive(U: vec4) -> vec4:
    """``(u, v, p, a)`` of a conserved state ``(rho, rho u, rho v, rho E)``: one divide, one sqrt."""
    ir = 1.0 / U[0]
    u = U[1] * ir
    v = U[2] * ir
    p = (GAMMA - 1.0) * (U[3] - 0.5 * (U[1] * u + U[2] * v))
    return vec4(u, v, p, ti.sqrt(GAMMA * ti.abs(p) * ir))


@ti.func
def conserved(rho: ti.f64, u: ti.f64, v: ti.f64, p: ti.f64) -> vec4:
    """``(rho, rho u, rho v, rho E)`` from primitive variables."""
    return vec4(rho, rho * u, rho * v, p / (GAMMA - 1.0) + 0.5 * rho * (u * u + v * v))


@ti.func
def ale_flux(U: vec4, W: vec4, S: vec2, Vg: ti.f64) -> vec4:
    """Convective flux :math:`H(U; S, V_g)` through a moving face (module notes)."""
    qs = W[0] * S[0] + W[1] * S[1]
    rel = qs - Vg
    return vec4(U[0] * rel, U[1] * rel + W[2] * S[0], U[2] * rel + W[2] * S[1], U[3] * rel + W[2] * qs)


@ti.func
def farfield_state(U: vec4, W: vec4, S: vec2, L: ti.f64, Vg: ti.f64, Winf: vec4) -> vec4:
    """Boundary state of the characteristic far field (module notes).

    ``U, W`` interior conserved and primitive states, ``S`` outward scaled normal of length ``L``,
    ``Vg`` swept normal velocity, ``Winf`` free stream ``(rho, u, v, p)``.
    """
    nx = S[0] / L
    ny = S[1] / L
    vn = Vg / L
    rho_i = U[0]
    qn_i = W[0] * nx + W[1] * ny
    a_i = W[3]
    a_inf = ti.sqrt(GAMMA * Winf[3] / Winf[0])
    qn_inf = Winf[1] * nx + Winf[2] * ny
    Rp = qn_i + 2.0 * a_i / (GAMMA - 1.0)
    Rm = qn_inf - 2.0 * a_inf / (GAMMA - 1.0)
    Ub = vec4(0.0, 0.0, 0.0, 0.0)
    if qn_inf - vn <= -a_inf:  # supersonic inflow: all from the free stream
        Ub = conserved(Winf[0], Winf[1], Winf[2], Winf[3])
    elif qn_i - vn >= a_i:  # supersonic outflow: all from the interior
        Ub = U
    else:
        qn_b = 0.5 * (Rp + Rm)
        a_b = 0.25 * (GAMMA - 1.0) * (Rp - Rm)
        s = 0.0
        ub = 0.0
        vb = 0.0
        if qn_b - vn < 0.0:  # inflow
            s = Winf[3] / ti.pow(Winf[0], GAMMA)
            ub = Winf[1] + (qn_b - qn_inf) * nx
            vb = Winf[2] + (qn_b - qn_inf) * ny
        else:  # outflow
            s = W[2] / ti.pow(rho_i, GAMMA)
            ub = W[0] + (qn_b - qn_i) * nx
            vb = W[1] + (qn_b - qn_i) * ny
        rho_b = ti.pow(a_b * a_b / (GAMMA * s), 1.0 / (GAMMA - 1.0))
        p_b = rho_b * a_b * a_b / GAMMA
        Ub = conserved(rho_b, ub, vb, p_b)
    return Ub
