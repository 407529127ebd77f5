"""``theodorsen``: incompressible 2-D unsteady thin-airfoil aerodynamics for the typical section.

The fast, linear test bed on which every coupling scheme and the whole harness run in seconds.  It
ignores the Mach number (and says so once): it is not physical at transonic speeds.

Model (Theodorsen 1935, NACA Rep. 496; Wagner's indicial function in R.T. Jones' two-exponential form,
Jones 1940, NACA Rep. 681; state-space form as in Bisplinghoff, Ashley & Halfman 1955 sec. 5-6 and
Hodges & Pierce 2011 sec. 5.5).  With ``xi = h/b`` (positive down), pitch ``alpha`` (nose up), the
elastic axis ``a`` semichords aft of mid-chord, reduced time ``s = U t / b`` and ``(.)_s = d/ds``:

.. math::
    Q = \\alpha + \\xi_s + (\\tfrac12 - a) \\alpha_s
    \\qquad \\text{(three-quarter-chord downwash angle)}

    \\Phi(s) = 1 - A_1 e^{-b_1 s} - A_2 e^{-b_2 s}, \\quad A_1 = 0.165,\\ b_1 = 0.0455,\\ A_2 = 0.335,\\ b_2 = 0.3

    z_i' = Q - b_i z_i, \\qquad
    Q_{\\mathrm{eff}} = (1 - A_1 - A_2) Q + A_1 b_1 z_1 + A_2 b_2 z_2

    c_l = 2\\pi Q_{\\mathrm{eff}} + \\pi(\\xi_{ss} + \\alpha_s - a \\alpha_{ss}), \\qquad
    c_m = \\pi(a + \\tfrac12) Q_{\\mathrm{eff}}
          + \\tfrac{\\pi}{2}\\left[a \\xi_{ss} - (\\tfrac12 - a)\\alpha_s - (\\tfrac18 + a^2)\\alpha_{ss}\\right]

and the generalised forces of :func:`benchsuite.structure.typical_section` are
``F = (V*^2 / pi) [-c_l, 2 c_m]``, with ``d/ds = (1 / k_s) d/dtau``, ``k_s = V* sqrt(mu)``.

The acceleration (apparent-mass) terms equal ``-M_a q''`` with
``M_a = (1/mu) [[1, -a], [-a, 1/8 + a^2]]``.  By default (``apparent_mass = "structure"``) they are
handed to the structure's mass matrix exactly (:meth:`Theodorsen.added_mass`), so that the force
this solver returns is a function of position and velocity only, as in compressible flow.  With
``apparent_mass = "flow"`` they stay in the force, with ``q''_n+1`` the second derivative of the
step's cubic Hermite path at its end: ``O(dt^2)`` on exact data, but on a scheme's data its local
error divided by ``dt^2`` (on trapezoidal data it reduces to ``(q'_n+1 - q'_n) / dt``), which is
what costs the schemes their order in that mode (shown in the tests, not hidden).

Time integration of the lag states within a step: the boundary path is the cubic Hermite
interpolant of ``(q, q')`` at the two ends; ``Q`` along it is a cubic in time and the lag equations
are integrated over it by the exact exponential integrator with an 8-point Gauss-Legendre rule for
the convolution (exact to round-off for all steps used here).  ``time_order = 2`` uses BDF2 instead
(trapezoidal first step), as a CFD solver's dual time stepping would.
"""

from __future__ import annotations

import logging
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from benchsuite.api import BenchsuiteError, Case, FlowSolver, RunSetup, Setting
from benchsuite.hookspecs import hookimpl
from benchsuite.structure import Structure, structure_from_case

log = logging.getLogger("benchsuite")

# R.T. Jones' approximation of Wagner's function (Jones 1940)
A1, B1, A2, B2 = 0.165, 0.0455, 0.335, 0.3
PHI0 = 1.0 - A1 - A2
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _section_params(structure: Structure) -> float:
    if structure.kind != "typical-section":
        raise BenchsuiteError("flow solver 'theodorsen' needs a typical-section structure")
    return float(structure.params["a"])


def apparent_mass_matrix(a: float, mu: float) -> NDArray:
    """``M_a = (1/mu) [[1, -a], [-a, 1/8 + a^2]]``, the noncirculatory acceleration terms."""
    return np.array([[1.0, -a], [-a, 0.125 + a * a]]) / mu


def force_maps(a: float, vstar: float, mu: float) -> tuple[NDArray, NDArray, NDArray]:
    """``(Cq, Cv, Cz)`` with ``F = Cq q + Cv q' + Cz z`` (acceleration terms excluded).

    Notes
    -----
    .. math::
        F = V^{*2} \\begin{bmatrix} -(2 Q_{\\mathrm{eff}} + \\alpha'/k_s) \\\\
              2 (a + \\tfrac12) Q_{\\mathrm{eff}} - (\\tfrac12 - a)\\alpha'/k_s \\end{bmatrix}
    """
    ks = vstar * np.sqrt(mu)
    v2 = vstar * vstar
    # Q = cq . q + cv . q'
    cq = np.array([0.0, 1.0])
    cv = np.array([1.0, 0.5 - a]) / ks
    w_lift, w_mom = -2.0 * v2, 2.0 * (a + 0.5) * v2     # coefficients of Q_eff in F
    Cq = np.outer([w_lift, w_mom], PHI0 * cq)
    Cv = np.outer([w_lift, w_mom], PHI0 * cv)
    Cv[0, 1] += -v2 / ks                                # -V*^2 alpha'/k_s
    Cv[1, 1] += -v2 * (0.5 - a) / ks                    # -V*^2 (1/2 - a) alpha'/k_s
    Cz = np.outer([w_lift, w_mom], [A1 * B1, A2 * B2])
    return Cq, Cv, Cz


def monolithic_matrix(structure: Structure, vstar: float) -> NDArray:
    """The coupled continuous system ``X' = S X``, ``X = [q, q', z]`` (time ``omega_alpha t``)."""
    a, mu = _section_params(structure), structure.mu
    ks = vstar * np.sqrt(mu)
    Mt = structure.M + apparent_mass_matrix(a, mu)
    Cq, Cv, Cz = force_maps(a, vstar, mu)
    Minv = np.linalg.inv(Mt)
    S = np.zeros((6, 6))
    S[0:2, 2:4] = np.eye(2)
    S[2:4, 0:2] = Minv @ (Cq - structure.K)
    S[2:4, 2:4] = Minv @ (Cv - structure.G)
    S[2:4, 4:6] = Minv @ Cz
    # z_i' = k_s (Q - b_i z_i)
    cq = np.array([0.0, 1.0])
    cv = np.array([1.0, 0.5 - a]) / ks
    S[4:6, 0:2] = ks * np.outer([1.0, 1.0], cq)
    S[4:6, 2:4] = ks * np.outer([1.0, 1.0], cv)
    S[4:6, 4:6] = -ks * np.diag([B1, B2])
    return S


def critical_growth(structure: Structure, vstar: float) -> tuple[float, float]:
    """``(growth_rate, frequency)`` of the least stable oscillatory eigenvalue at ``vstar``."""
    lam = np.linalg.eigvals(monolithic_matrix(structure, vstar))
    osc = lam[np.abs(lam.imag) > 1e-8]
    k = int(np.argmax(osc.real))
    return float(osc[k].real), float(abs(osc[k].imag))


def flutter_point(structure: Structure, vmin: float = 0.02, vmax: float = 20.0, samples: int = 400) -> tuple[float, float]:
    """Lowest ``vstar`` where an oscillatory eigenvalue of the monolithic system crosses into growth."""
    vs = np.geomspace(vmin, vmax, samples)
    g = [critical_growth(structure, v)[0] for v in vs]
    for i in range(1, len(vs)):
        if g[i - 1] < 0.0 <= g[i]:
            vf = brentq(lambda v: critical_growth(structure, v)[0], vs[i - 1], vs[i], xtol=1e-13, rtol=1e-14)
            return vf, critical_growth(structure, vf)[1]
    raise BenchsuiteError(f"theodorsen: no flutter between V* = {vmin} and {vmax}")


@lru_cache(maxsize=64)
def _flutter_point_cached(M: bytes, K: bytes, G: bytes, mu: float, a: float) -> tuple[float, float]:
    st = Structure(M=np.frombuffer(M).reshape(2, 2), K=np.frombuffer(K).reshape(2, 2),
                   G=np.frombuffer(G).reshape(2, 2), mu=mu, kind="typical-section", params={"a": a})
    return flutter_point(st)


def _hermite_weights(theta: NDArray, h: float):
    """Cubic Hermite basis (values and d/dt) for ``q(theta h) = H00 q0 + H10 h q0' + H01 q1 + H11 h q1'``."""
    t2, t3 = theta**2, theta**3
    H = np.stack([2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + theta) * h, -2 * t3 + 3 * t2, (t3 - t2) * h])
    dH = np.stack([6 * t2 - 6 * theta, (3 * t2 - 4 * theta + 1) * h, -6 * t2 + 6 * theta, (3 * t2 - 2 * theta) * h]) / h
    return H, dH


class Theodorsen(FlowSolver):
    """Wagner/Jones state-space aerodynamics of the typical section (see module docstring)."""

    name = "theodorsen"
    description = "incompressible unsteady thin-airfoil theory (Wagner/Jones), linear state space"
    settings_spec = {
        "time_order": Setting(4, "4: exact exponential integrator on the Hermite path; 2: BDF2", choices=(2, 4)),
        "apparent_mass": Setting("structure", "where the noncirculatory acceleration terms go", choices=("structure", "flow")),
    }
    _warned_mach = False

    # -- preparation ---------------------------------------------------------------------
    def prepare(self, case: Case, mach: float) -> None:
        self.case = case
        self.structure = structure_from_case(case)
        self.a = _section_params(self.structure)
        if mach > 0.0 and not Theodorsen._warned_mach:
            log.warning("theodorsen is incompressible: Mach %.3g is ignored", mach)
            Theodorsen._warned_mach = True

    def added_mass(self, case, structure, vstar):
        if self.settings["apparent_mass"] == "structure":
            return apparent_mass_matrix(_section_params(structure), structure.mu)
        return None

    def reference_flutter(self, case: Case, mach: float) -> tuple[float, float]:
        st = structure_from_case(case)
        return _flutter_point_cached(st.M.tobytes(), st.K.tobytes(), st.G.tobytes(), st.mu, _section_params(st))

    def monolithic_matrix(self, case, structure, vstar):
        return monolithic_matrix(structure, vstar)

    # -- a run -----------------------------------------------------------------------------
    def start(self, run: RunSetup) -> NDArray:
        st = run.structure
        a, mu, vstar, h = _section_params(st), st.mu, run.vstar, run.dt
        self.h = h
        self.ks = vstar * np.sqrt(mu)
        lam = self.ks * np.array([B1, B2])                 # lag decay rates in tau
        self.Cq, self.Cv, self.Cz = force_maps(a, vstar, mu)
        self.Ma = apparent_mass_matrix(a, mu)
        self.acc_in_flow = self.settings["apparent_mass"] == "flow"
        cq = np.array([0.0, 1.0])
        cv = np.array([1.0, 0.5 - a]) / self.ks
        # exact integrator: z(h) = e^{-lam h} z(0) + k_s int_0^h e^{-lam (h - s)} Q(s) ds on the Hermite path
        theta = 0.5 * (_GL_X + 1.0)
        H, dH = _hermite_weights(theta, h)                 # (4, n_gauss)
        kern = np.exp(-np.outer(lam, (1.0 - theta) * h)) * (0.5 * h * _GL_W)   # (2, n_gauss)
        # Q(s_g) = sum_j [H_j(g) cq + dH_j(g) cv] . x_j, x_j in (q0, q0', q1, q1')
        rows = [np.concatenate([H[j][:, None] * cq + dH[j][:, None] * cv for j in range(4)], axis=1)]
        Qmap = rows[0]                                      # (n_gauss, 8)
        self.W = self.ks * kern @ Qmap                      # (2, 8)
        self.decay = np.exp(-lam * h)
        # BDF2 alternative
        self.lam = lam
        self.cq, self.cv = cq, cv
        # Hermite second derivative at the end of the step: (6 q0 + 2h q0' - 6 q1 + 4h q1') / h^2
        self.acc_end = np.array([6.0, 2.0 * h, -6.0, 4.0 * h]) / h**2
        self.q = np.asarray(run.q0, float).copy()
        self.qd = np.asarray(run.qdot0, float).copy()
        self.z = np.zeros(2)
        self.z_prev = None
        self.nsteps = 0
        F = self._forces(self.q, self.qd, self.z)
        if self.acc_in_flow:
            # consistent initial acceleration: (M + M_a) q'' = F_pv - K q - G q'
            qdd = np.linalg.solve(st.M + self.Ma, F - st.K @ self.q - st.G @ self.qd)
            F = F - self.Ma @ qdd
        return F

    def _forces(self, q, qd, z):
        return self.Cq @ q + self.Cv @ qd + self.Cz @ z

    def advance(self, q: NDArray, qdot: NDArray) -> NDArray:
        with self._timed():
            q = np.asarray(q, float)
            qd = np.asarray(qdot, float)
            if self.settings["time_order"] == 4:
                z_new = self.decay * self.z + self.W @ np.concatenate((self.q, self.qd, q, qd))
            else:
                Q1 = self.cq @ q + self.cv @ qd
                hl = self.h * self.lam
                if self.z_prev is None:                    # trapezoidal first step
                    Q0 = self.cq @ self.q + self.cv @ self.qd
                    z_new = ((1.0 - 0.5 * hl) * self.z + self.h * self.ks * 0.5 * (Q0 + Q1)) / (1.0 + 0.5 * hl)
                else:                                      # BDF2: (3z1 - 4z0 + z_-1)/(2h) = k_s (Q1 - b z1)
                    z_new = (4.0 * self.z - self.z_prev + 2.0 * self.h * self.ks * Q1) / (3.0 + 2.0 * hl)
                self.z_prev = self.z
            F = self.Cq @ q + self.Cv @ qd + self.Cz @ z_new
            if self.acc_in_flow:
                w = self.acc_end
                qdd = w[0] * self.q + w[1] * self.qd + w[2] * q + w[3] * qd
                F = F - self.Ma @ qdd
            self.q, self.qd, self.z = q.copy(), qd.copy(), z_new
            self.nsteps += 1
            self.counters.fluid_solves += 1
            self.counters.pseudo_iterations += 1
        return F

    def step_seconds(self) -> float | None:
        """About 3e-5 s a step with a scheme's own work (20 periods at N = 100 in well under 0.1 s)."""
        return 3e-5

    def checkpoint(self):
        return (self.q.copy(), self.qd.copy(), self.z.copy(),
                None if self.z_prev is None else self.z_prev.copy(), self.nsteps)

    def restore(self, token) -> None:
        q, qd, z, zp, n = token
        self.q, self.qd, self.z = q.copy(), qd.copy(), z.copy()
        self.z_prev = None if zp is None else zp.copy()
        self.nsteps = n


@hookimpl
def benchsuite_flow_solvers():
    return [Theodorsen]
