"""Modal structures in generalised coordinates, and their state-space form.

.. math::
    M \\ddot q + G \\dot q + K q = F, \\qquad
    E = \\begin{bmatrix} q \\\\ \\dot q \\end{bmatrix}, \\qquad
    \\dot E = A E + B F, \\quad
    A = \\begin{bmatrix} 0 & I \\\\ -M^{-1} K & -M^{-1} G \\end{bmatrix}, \\quad
    B = \\begin{bmatrix} 0 \\\\ M^{-1} \\end{bmatrix}

(Zhang, Jiang & Ye 2007, eqns 2-3).  Time is nondimensional, ``tau = omega_ref t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from benchsuite.api import BenchsuiteError, Case

TYPICAL_SECTION_KEYS = ("a", "x_alpha", "r_alpha2", "omega_ratio", "mu")
MODAL_KEYS = ("generalized_masses", "mu", "omega_ref")  # and frequencies or generalized_stiffnesses


@dataclass(frozen=True)
class Structure:
    """``M q'' + G q' + K q = F`` in nondimensional time ``tau = omega_ref t``.

    Attributes
    ----------
    M, G, K : ndarray
        Mass, damping and stiffness matrices (``n_dof x n_dof``).
    mu : float
        Mass ratio; with ``vstar`` it fixes the flow's speed ``U / (b omega_ref) = vstar sqrt(mu)``.
    kind : str
        ``typical-section`` or ``modal``.
    params : dict
        The parameters it was built from (the typical section's ``a``, ``x_alpha`` ...).
    dof_names : tuple of str
        Names of the generalised coordinates, for tables and plots.
    """

    M: NDArray
    G: NDArray
    K: NDArray
    mu: float
    kind: str = "modal"
    params: dict = field(default_factory=dict)
    dof_names: tuple[str, ...] = ()

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    def with_added_mass(self, Ma: NDArray | None) -> "Structure":
        """The same structure with ``M + Ma`` (a flow solver's apparent mass moved to the structure)."""
        if Ma is None:
            return self
        return replace(self, M=self.M + np.asarray(Ma, dtype=float))

    def state_space(self) -> tuple[NDArray, NDArray]:
        """``(A, B)`` of ``E' = A E + B F`` (eqn 3)."""
        n = self.n_dof
        Minv = np.linalg.inv(self.M)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv @ self.K
        A[n:, n:] = -Minv @ self.G
        B = np.zeros((2 * n, n))
        B[n:, :] = Minv
        return A, B

    def natural_frequencies(self) -> NDArray:
        """Undamped natural frequencies (in units of ``omega_ref``), ascending."""
        w2 = np.linalg.eigvals(np.linalg.solve(self.M, self.K)).real
        return np.sqrt(np.sort(w2))


def typical_section(a: float, x_alpha: float, r_alpha2: float, omega_ratio: float, mu: float,
                    zeta_h: float = 0.0, zeta_alpha: float = 0.0) -> Structure:
    """The pitch-plunge typical section, ``q = [h/b, alpha]``, ``h`` positive down, time ``omega_alpha t``.

    Notes
    -----
    Dividing the plunge equation by ``m b omega_alpha^2`` and the pitch equation by
    ``m b^2 omega_alpha^2`` (Bisplinghoff, Ashley & Halfman; Isogai 1979):

    .. math::
        \\begin{bmatrix} 1 & x_\\alpha \\\\ x_\\alpha & r_\\alpha^2 \\end{bmatrix} \\ddot q
        + \\begin{bmatrix} (\\omega_h/\\omega_\\alpha)^2 & 0 \\\\ 0 & r_\\alpha^2 \\end{bmatrix} q
        = \\frac{V^{*2}}{\\pi} \\begin{bmatrix} -c_l \\\\ 2 c_m \\end{bmatrix}

    with ``a`` the elastic axis in semichords aft of mid-chord, ``x_alpha`` the centre of gravity aft
    of the elastic axis in semichords, ``mu = m / (pi rho b^2)``.
    """
    if mu <= 0 or r_alpha2 <= 0 or omega_ratio <= 0:
        raise BenchsuiteError("typical section: mu, r_alpha2 and omega_ratio must be positive")
    M = np.array([[1.0, x_alpha], [x_alpha, r_alpha2]])
    K = np.diag([omega_ratio**2, r_alpha2])
    G = np.diag([2 * zeta_h * omega_ratio, 2 * zeta_alpha * r_alpha2])
    if np.linalg.det(M) <= 0:
        raise BenchsuiteError("typical section: mass matrix not positive definite (x_alpha^2 >= r_alpha2)")
    params = dict(a=a, x_alpha=x_alpha, r_alpha2=r_alpha2, omega_ratio=omega_ratio, mu=mu)
    return Structure(M=M, G=G, K=K, mu=mu, kind="typical-section", params=params, dof_names=("h/b", "alpha"))


def modal_structure(generalized_masses, frequencies=None, mu: float | None = None, omega_ref: float | None = None,
                    damping_ratios=None, generalized_stiffnesses=None, **params) -> Structure:
    """A structure of uncoupled normal modes, nondimensionalised by ``omega_ref`` and the first mass.

    The natural frequencies (rad/s) are given, or follow from generalised stiffnesses,
    ``omega_i = sqrt(k_i / m_i)`` (as a finite-element model gives its modes); other keywords are
    kept in ``params`` (a case's reference lengths, its mode-shape file).

    Notes
    -----
    .. math:: m_i \\ddot q_i + 2 \\zeta_i m_i \\omega_i \\dot q_i + m_i \\omega_i^2 q_i = F_i

    divided by ``m_1 omega_ref^2`` with time ``omega_ref t``.
    """
    if mu is None or omega_ref is None:
        raise BenchsuiteError("modal structure: mu and omega_ref are required")
    m = np.asarray(generalized_masses, dtype=float)
    if (frequencies is None) == (generalized_stiffnesses is None):
        raise BenchsuiteError("modal structure: give frequencies or generalized_stiffnesses (one of them)")
    if generalized_stiffnesses is not None:
        k = np.asarray(generalized_stiffnesses, dtype=float)
        if k.shape != m.shape or np.any(k <= 0) or np.any(m <= 0):
            raise BenchsuiteError("modal structure: generalized_stiffnesses must match generalized_masses and be positive")
        frequencies = [float(v) for v in np.sqrt(k / m)]
        params = dict(params, generalized_stiffnesses=list(k))
    w = np.asarray(frequencies, dtype=float) / float(omega_ref)
    z = np.zeros_like(m) if damping_ratios is None else np.asarray(damping_ratios, dtype=float)
    if m.shape != w.shape or m.shape != z.shape or m.ndim != 1 or np.any(m <= 0):
        raise BenchsuiteError("modal structure: generalized_masses, frequencies, damping_ratios must match and be positive")
    mn = m / m[0]
    params = dict(params, generalized_masses=list(m), frequencies=list(frequencies), omega_ref=omega_ref)
    return Structure(M=np.diag(mn), G=np.diag(2 * z * mn * w), K=np.diag(mn * w**2), mu=mu, kind="modal",
                     params=params, dof_names=tuple(f"q{i + 1}" for i in range(len(m))))


def structure_from_case(case: Case) -> Structure:
    """Build the structure a case describes (``[structure]`` table of its TOML)."""
    return structure_from_config(case.name, case.structure)


def structure_from_config(name: str, structure: dict) -> Structure:
    """Build a structure from a case's ``[structure]`` table (``name``: the case's, for messages)."""
    s = dict(structure)
    kind = s.pop("kind", "typical-section")
    for key, value in s.items():
        values = value if isinstance(value, (list, tuple)) else [value]
        if any(isinstance(v, float) and not np.isfinite(v) for v in values):
            raise BenchsuiteError(f"case {name!r}: [structure] {key} = {value!r} is not a finite number")
    if kind == "typical-section":
        missing = [k for k in TYPICAL_SECTION_KEYS if k not in s]
        if missing:
            raise BenchsuiteError(f"case {name!r}: [structure] lacks {missing[0]!r} (typical section needs {', '.join(TYPICAL_SECTION_KEYS)})")
        extra = {k: s[k] for k in ("zeta_h", "zeta_alpha") if k in s}
        return typical_section(*(float(s[k]) for k in TYPICAL_SECTION_KEYS), **extra)
    if kind == "modal":
        missing = [k for k in MODAL_KEYS if k not in s]
        if not missing and "frequencies" not in s and "generalized_stiffnesses" not in s:
            missing = ["frequencies"]
        if missing:
            raise BenchsuiteError(f"case {name!r}: [structure] lacks {missing[0]!r} (modal needs "
                                  f"{', '.join(MODAL_KEYS)}, and frequencies or generalized_stiffnesses)")
        return modal_structure(**s)
    raise BenchsuiteError(f"case {name!r}: unknown structure kind {kind!r} (typical-section or modal)")


def initial_state(case: Case) -> tuple[NDArray, NDArray]:
    """``(q0, qdot0)`` of a case's default perturbation (``qdot0[-1] = 0.01`` where it gives none)."""
    n = structure_from_case(case).n_dof
    q0 = np.zeros(n)
    qd0 = np.zeros(n)
    q0[: len(case.perturbation.get("q0", []))] = case.perturbation.get("q0", [])
    qd0[: len(case.perturbation.get("qdot0", []))] = case.perturbation.get("qdot0", [])
    if not (np.any(q0) or np.any(qd0)):
        qd0[-1] = 0.01
    return q0, qd0
