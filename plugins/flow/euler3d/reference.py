"""The residual and geometry of :mod:`~benchsuite_plugins.flow.euler3d.kernels` in vectorised numpy.

Written from the equations (the kernels' module notes), not from the kernels: where the kernels
treat each boundary face apart, this pads the state with two layers of ghost cells in every
direction and applies one face formula to all faces, then replaces the fluxes of the wall and far-
field faces; its volumes come from Gauss quadrature of the trilinear map's Jacobian, not from the
face-centroid formula.  The ghost cells:

* ``i``: periodic;
* ``j`` below the wall (``k < k_tip``): :math:`U_{-1} = 2 U_0 - U_1`, :math:`p_{-1} = p_0` (the wall
  face's own flux replaced); below the cut (``k >= k_tip``): the partner column
  ``ni - 1 - i``, :math:`U_{-m} = U_{m - 1}` of that column;
* ``k`` below the symmetry plane: the mirror images of cells 0 and 1;
* above the far fields: :math:`U_n = 2 U_{n-1} - U_{n-2}`, :math:`p_n = p_{n-1}` (the far-field face's
  flux replaced).

It is the correctness cross-check of the kernels (they agree to round-off) and the baseline the
benchmarks compare them with.
"""

from __future__ import annotations

import numpy as np

from benchsuite_plugins.flow.euler3d.physics import GAMMA

__all__ = ["NumpyResidual3D", "face_vectors", "gauss_volumes", "swept_volumes"]

_G = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)  # two-point Gauss-Legendre on [0, 1] (weights 1/2)


def _trilinear_volume(P):
    """Volumes of hexahedra ``P[..., a, b, c, :]`` (corner ``a, b, c``), by 2x2x2 Gauss quadrature of
    :math:`\\det \\partial \\mathbf{x} / \\partial (s, t, u)` (a polynomial of degree 2 in each variable,
    so the rule is exact)."""
    V = 0.0
    for s in _G:
        for t in _G:
            for u in _G:
                ws = np.array([1 - s, s])
                wt = np.array([1 - t, t])
                wu = np.array([1 - u, u])
                d = np.array([-1.0, 1.0])
                Js = np.einsum("...abcx,a,b,c->...x", P, d, wt, wu)
                Jt = np.einsum("...abcx,a,b,c->...x", P, ws, d, wu)
                Ju = np.einsum("...abcx,a,b,c->...x", P, ws, wt, d)
                V = V + np.einsum("...x,...x->...", Js, np.cross(Jt, Ju)) / 8.0
    return V


def _corners(X):
    """``(ni, nj, nk, 2, 2, 2, 3)`` corner nodes of each cell."""
    P = np.empty(tuple(s - 1 for s in X.shape[:3]) + (2, 2, 2, 3))
    for a in range(2):
        for b in range(2):
            for c in range(2):
                P[..., a, b, c, :] = X[a:X.shape[0] - 1 + a, b:X.shape[1] - 1 + b, c:X.shape[2] - 1 + c]
    return P


def gauss_volumes(X: np.ndarray) -> np.ndarray:
    """Cell volumes of the grid of nodes ``X``."""
    return _trilinear_volume(_corners(np.asarray(X, float)))


def face_vectors(X: np.ndarray):
    """Area vectors ``(Si, Sj, Sk)`` (half the cross product of the diagonals, ``+i, +j, +k``)."""
    X = np.asarray(X, float)

    def quad(a, b, c, d):
        return 0.5 * np.cross(c - a, d - b)

    Si = quad(X[1:, :-1, :-1], X[1:, 1:, :-1], X[1:, 1:, 1:], X[1:, :-1, 1:])
    Sj = quad(X[:-1, :, :-1], X[:-1, :, 1:], X[1:, :, 1:], X[1:, :, :-1])
    Sk = quad(X[:-1, :-1, :], X[1:, :-1, :], X[1:, 1:, :], X[:-1, 1:, :])
    return Si, Sj, Sk


def swept_volumes(Xa: np.ndarray, Xb: np.ndarray):
    """Volumes ``(dVi, dVj, dVk)`` the faces sweep from ``Xa`` to ``Xb``: those of the hexahedra with the
    face at ``Xa`` as bottom and at ``Xb`` as top (positive along the face normal)."""
    A, B = np.asarray(Xa, float), np.asarray(Xb, float)

    def hexes(a, b, axes):  # a, b: nodes of the faces' plane(s); axes: the face's two in-plane axes
        (p, q) = axes
        n0, n1 = a.shape[p] - 1, a.shape[q] - 1
        P = np.empty(tuple(a.shape[m] - (1 if m in axes else 0) for m in range(3)) + (2, 2, 2, 3))
        for t, Y in enumerate((a, b)):
            for u in range(2):
                for v in range(2):
                    sl = [slice(None)] * 3
                    sl[p] = slice(u, n0 + u)
                    sl[q] = slice(v, n1 + v)
                    P[..., t, u, v, :] = Y[tuple(sl)]
        return _trilinear_volume(P)

    dVi = hexes(A[1:], B[1:], (1, 2))  # (t, j, k) over the planes i + 1
    dVj = hexes(A, B, (2, 0))  # (t, k, i)
    dVk = hexes(A, B, (0, 1))  # (t, i, j)
    return dVi, dVj, dVk


def _prim(U):
    rho = U[..., 0]
    vel = U[..., 1:4] / rho[..., None]
    p = (GAMMA - 1.0) * (U[..., 4] - 0.5 * rho * np.sum(vel * vel, axis=-1))
    a = np.sqrt(GAMMA * np.abs(p) / rho)
    return vel, p, a


def _flux(U, S, Vg):
    vel, p, _ = _prim(U)
    qs = np.sum(vel * S, axis=-1)
    F = U * (qs - Vg)[..., None]
    F[..., 1:4] += p[..., None] * S
    F[..., 4] += p * qs
    return F


def _conserved(rho, vel, p):
    return np.concatenate([rho[..., None], rho[..., None] * vel,
                           (p / (GAMMA - 1.0) + 0.5 * rho * np.sum(vel * vel, axis=-1))[..., None]], axis=-1)


def _farfield(U, S, Vg, Winf):
    """Characteristic boundary state (the kernels' physics notes) for outward normals ``S``."""
    L = np.linalg.norm(S, axis=-1)
    n = S / L[..., None]
    vn = Vg / L
    vel, p, a = _prim(U)
    rho = U[..., 0]
    vinf = np.asarray(Winf[1:4])
    a_inf = np.sqrt(GAMMA * Winf[4] / Winf[0])
    qn_i = np.sum(vel * n, axis=-1)
    qn_inf = n @ vinf
    Rp = qn_i + 2.0 * a / (GAMMA - 1.0)
    Rm = qn_inf - 2.0 * a_inf / (GAMMA - 1.0)
    qn_b = 0.5 * (Rp + Rm)
    a_b = 0.25 * (GAMMA - 1.0) * (Rp - Rm)
    inflow = (qn_b - vn < 0.0)[..., None]
    s = np.where(inflow[..., 0], Winf[4] / Winf[0] ** GAMMA, p / rho**GAMMA)
    ub = np.where(inflow, vinf + (qn_b - qn_inf)[..., None] * n, vel + (qn_b - qn_i)[..., None] * n)
    rho_b = (a_b * a_b / (GAMMA * s)) ** (1.0 / (GAMMA - 1.0))
    Ub = _conserved(rho_b, ub, rho_b * a_b * a_b / GAMMA)
    Uinf = _conserved(np.full(rho.shape, Winf[0]), np.broadcast_to(vinf, vel.shape), np.full(rho.shape, Winf[4]))
    Ub = np.where((qn_inf - vn <= -a_inf)[..., None], Uinf, np.where((qn_i - vn >= a)[..., None], U, Ub))
    return Ub


def _sensor(p, axis):
    """JST sensor of the cells ``1 .. n - 2`` of ``p`` along ``axis`` (``p`` padded by one each side)."""
    n = p.shape[axis]
    pm, p0, pp = (np.take(p, np.arange(o, n - 2 + o), axis=axis) for o in range(3))
    return np.abs(pp - 2.0 * p0 + pm) / (pp + 2.0 * p0 + pm)


def _faces(Up, pp_, S, Vg, L, axis, k2, k4):
    """Flux minus dissipation through faces ``f = 0 .. n`` of direction ``axis`` (face ``f`` below cell
    ``f``) from states padded by two ghost cells each side along ``axis`` (``pp_``: pressures padded
    by two likewise)."""
    m = Up.shape[axis] - 4  # cells

    def cells(o):  # padded index o .. o + m  (n + 1 faces)
        return np.take(Up, np.arange(o, o + m + 1), axis=axis)

    Um, U0, U1, U2 = cells(0), cells(1), cells(2), cells(3)
    nu = _sensor(pp_, axis)  # sensors of padded cells 1 .. m + 2
    nu0 = np.take(nu, np.arange(0, m + 1), axis=axis)
    nu1 = np.take(nu, np.arange(1, m + 2), axis=axis)
    vel0, _, a0 = _prim(U0)
    vel1, _, a1 = _prim(U1)
    F = 0.5 * (_flux(U0, S, Vg) + _flux(U1, S, Vg))
    e2 = k2 * np.maximum(nu0, nu1)
    e4 = np.maximum(0.0, k4 - e2)
    lam = np.abs(np.sum(0.5 * (vel0 + vel1) * S, axis=-1) - Vg) + 0.5 * (a0 + a1) * L
    D = lam[..., None] * (e2[..., None] * (U1 - U0) - e4[..., None] * (U2 - 3.0 * U1 + 3.0 * U0 - Um))
    return F - D


class NumpyResidual3D:
    """The residual ``R(U)`` on the grid of nodes ``X`` with the face swept-volume rates ``Vi, Vj, Vk``.

    Parameters
    ----------
    X : ndarray
        Nodes, ``(ni + 1, nj + 1, nk + 1, 3)``.
    k_tip : int
        First cell layer of the cut.
    Winf : array_like
        Free stream ``(rho, u, v, w, p)``.
    Vi, Vj, Vk : ndarray, optional
        Swept-volume rates of the faces (default zero).
    """

    def __init__(self, X, k_tip, Winf, Vi=None, Vj=None, Vk=None, k2=0.5, k4=1.0 / 32.0, transparent_wall=False):
        X = np.asarray(X, float)
        self.Si, self.Sj, self.Sk = face_vectors(X)
        self.vol = gauss_volumes(X)
        z = np.zeros
        self.Vi = z(self.Si.shape[:3]) if Vi is None else np.asarray(Vi, float)
        self.Vj = z(self.Sj.shape[:3]) if Vj is None else np.asarray(Vj, float)
        self.Vk = z(self.Sk.shape[:3]) if Vk is None else np.asarray(Vk, float)
        self.k_tip, self.Winf = int(k_tip), np.asarray(Winf, float)
        self.k2, self.k4, self.transparent_wall = float(k2), float(k4), bool(transparent_wall)

    @classmethod
    def from_kernels(cls, kern, k2=0.5, k4=1.0 / 32.0):
        """On the current grid and face speeds of an
        :class:`~benchsuite_plugins.flow.euler3d.kernels.Euler3DKernels`."""
        return cls(kern.X.to_numpy(), kern.k_tip, kern.Winf.to_numpy(), kern.Vi.to_numpy(), kern.Vj.to_numpy(),
                   kern.Vk.to_numpy(), k2, k4, bool(kern.transparent_wall))

    def __call__(self, U: np.ndarray, phi: float = 0.0, inv_dt: float = 0.0, Sn: np.ndarray | None = None):
        """``R(U)`` (with ``phi, inv_dt, Sn``: ``R(U) + (phi V U - Sn) / dt``)."""
        U = np.asarray(U, float)
        ni, nj, nk = U.shape[:3]
        kt = self.k_tip
        _, p, _ = _prim(U)
        k2, k4 = self.k2, self.k4
        # ---- i: periodic
        Upi = np.concatenate([U[-2:], U, U[:2]], axis=0)
        ppi = np.concatenate([p[-2:], p, p[:2]], axis=0)
        Sf = np.concatenate([self.Si[-1:], self.Si], axis=0)  # faces f = 0 .. ni, f = 0 the periodic i = -1/2
        Vf = np.concatenate([self.Vi[-1:], self.Vi], axis=0)
        Fi = _faces(Upi, ppi, Sf, Vf, np.linalg.norm(Sf, axis=-1), 0, k2, k4)[1:]  # faces i + 1/2
        # ---- j: wall or cut below, far field above
        partner = U[::-1, :2][:, ::-1]  # rows ni-1-i, cells (1, 0) -> ghosts (-2, -1)
        pp_partner = p[::-1, :2][:, ::-1]
        wall_g = np.stack([2.0 * U[:, 0] - U[:, 1]] * 2, axis=1)
        cut = (np.arange(nk) >= kt)[None, None, :]
        gj = np.where(cut[..., None], partner, wall_g)
        gpj = np.where(cut, pp_partner, np.stack([p[:, 0]] * 2, axis=1))
        top = np.stack([2.0 * U[:, -1] - U[:, -2]] * 2, axis=1)
        Upj = np.concatenate([gj, U, top], axis=1)
        ppj = np.concatenate([gpj, p, np.stack([p[:, -1]] * 2, axis=1)], axis=1)
        Fj = _faces(Upj, ppj, self.Sj, self.Vj, np.linalg.norm(self.Sj, axis=-1), 1, k2, k4)
        S0, V0 = self.Sj[:, 0], self.Vj[:, 0]
        if self.transparent_wall:
            Fw = _flux(_farfield(U[:, 0], -S0, -V0, self.Winf), S0, V0)
        else:
            Fw = np.concatenate([np.zeros(p[:, 0].shape + (1,)), p[:, 0, :, None] * S0, (p[:, 0] * V0)[..., None]],
                                axis=-1)
        Fj[:, 0, :kt] = Fw[:, :kt]
        Fj[:, -1] = _flux(_farfield(U[:, -1], self.Sj[:, -1], self.Vj[:, -1], self.Winf), self.Sj[:, -1],
                          self.Vj[:, -1])
        # ---- k: symmetry plane below (mirror ghosts), far field above
        mirror = U[:, :, 1::-1].copy()
        mirror[..., 2] *= -1.0
        topk = np.stack([2.0 * U[:, :, -1] - U[:, :, -2]] * 2, axis=2)
        Upk = np.concatenate([mirror, U, topk], axis=2)
        ppk = np.concatenate([p[:, :, 1::-1], p, np.stack([p[:, :, -1]] * 2, axis=2)], axis=2)
        Fk = _faces(Upk, ppk, self.Sk, self.Vk, np.linalg.norm(self.Sk, axis=-1), 2, k2, k4)
        Fk[:, :, -1] = _flux(_farfield(U[:, :, -1], self.Sk[:, :, -1], self.Vk[:, :, -1], self.Winf),
                             self.Sk[:, :, -1], self.Vk[:, :, -1])
        R = Fi - np.roll(Fi, 1, axis=0) + Fj[:, 1:] - Fj[:, :-1] + Fk[:, :, 1:] - Fk[:, :, :-1]
        if Sn is not None:
            R = R + inv_dt * (phi * self.vol[..., None] * U - Sn)
        return R
