"""Full-approximation-storage multigrid for euler3d's pseudo-time iterations (Jameson's FAS cycles in 3D).

euler2d's cycle (:mod:`benchsuite_plugins.flow.euler2d.multigrid`, after Jameson, Appl. Math.
Comput. 13, 1983; Blazek 2005, sec. 9.4) on the O-H grid, with what the third dimension and the
deforming grid change.

Levels
------
Level ``l + 1`` takes every other node of level ``l`` in all three directions (``X[::2, ::2, ::2]``),
so a coarse cell is the union of eight fine cells.  The topology survives: the seam ``i = ni`` stays
node 0, the cut's partner of fine cell ``2 I`` (``ni - 1 - 2 I``) lies in coarse cell
``ni / 2 - 1 - I``, the cut starts at ``k_tip / 2``, and the symmetry plane's nodes stay on it.
Coarsening stops where ``ni / 2``, ``nj``, ``nk`` or ``k_tip`` is odd or a direction would fall below
4 cells (the coarse mesh, 96 x 28 x 40, gives 48 x 14 x 20 and 24 x 7 x 10).  Every level moves
with the wing: its nodes are the fine grid's at the same indices, and it keeps its own swept volumes,
so each level's face speeds satisfy its own geometric conservation law.

Cycle
-----
As euler2d's: one five-stage iteration on each level on the way down, one more on the finest after
its correction,

.. math::
    U_{l+1}^{(0)} = \\frac{\\sum V_l U_l}{\\sum V_l}, \\qquad
    P_{l+1} = \\sum \\left[R^*_l(U_l) + P_l\\right] - R_{l+1}\\left(U_{l+1}^{(0)}\\right), \\qquad
    U_l \\leftarrow U_l + I_{l+1}^{l} \\left(U_{l+1} - U_{l+1}^{(0)}\\right),

the sums over the eight fine cells of a coarse cell.  The coarse level's physical-time term is
:math:`\\phi V_{l+1} (U - U^{(0)}_{l+1}) / \\Delta t`: its source is :math:`\\phi V_{l+1} U^{(0)}_{l+1}`,
set at each restriction.  The source of the fine level's BDF history cancels out of the FAS
correction (it is a constant of the coarse problem), so the coarse levels need no time history of
their own; the forcing carries the fine level's whole unsteady residual, and the converged fine
solution does not depend on the coarse levels (the FAS property): the cycle changes how fast the
pseudo-time iterations converge, not what they converge to.  :math:`I_{l+1}^l` is trilinear
interpolation between cell centres (weights 27, 9, 9, 9, 3, 3, 3, 1 over 64; past the wall, the cut,
the far field and the symmetry plane the missing neighbour is the cell's own).

The coarse levels solve a more dissipative problem (euler2d's practice): :math:`\\varepsilon^{(2)}
\\geq` ``coarse_e2`` and no fourth difference, the five-stage scheme at ``coarse_cfl``, no residual
smoothing.
Where the cycle fails (the solver's module notes give its cost): on the coarse wing mesh at M 0.901,
two levels, a bending-torsion step from rest (``q = (0.05, 0.03, 0, 0) sin(omega_f t)``, N = 50),
``coarse_cfl`` 3 diverges in the first step at cycle 28.  The coarse correction grows about 1.2 times
a cycle from 1.7e-3 to 0.27 (relative density) at one place, the coarse wall cells at the trailing
edge of the root section (``I = 47, J = 0-2, K = 0``), while the largest forcing sits at the leading
edge's (``I = 24``, ``|P_rho| / V`` 81).  Not the coarse cells' pseudo-time step: spectral radii
summed face by face rather than from the mean of opposite faces (larger on a distorted cell) diverged
at the same cycle, residual 1.34e1 against 1.32e1.  More first-order dissipation on the coarse level
is: ``coarse_e2`` 0.4 converges at ``coarse_cfl`` 3, but in 46, 45 and 48 cycles for the first three
steps (15.1 s for steps 2-3), where ``coarse_cfl`` 1 (``coarse_e2`` 0.15) takes 21, 25 and 45 cycles
(11.1 s) and the single grid 45, 53 and 116 iterations (11.1 s) (one thread, at 5eb71d9, beside two
3D runs).  On the medium mesh (192 x 56 x 80), the same motion from a steady start converged to a
drop of 2e-3 (501 iterations; one thread beside two 3D runs, at bf85ed2): the single grid reaches
the cap of 300 iterations in steps 1 and 2 (277 and 262 s), its forces 0.2 % (F1) and 1.4 % (F2,
step 1) off the converged step's; three levels (coarse CFL 1) converge in 169, 127 and 213 cycles
(473, 327 and 579 s: 2.7 s a cycle against 0.9 s a single-grid iteration).  The cycle converges
where the single grid does not, but not fast: the wall's thin cells again, presumably.
"""


import numpy as np
import taichi as ti

from benchsuite_plugins.flow.euler3d.kernels import Euler3DKernels

__all__ = ["Multigrid3D", "coarse_grids"]


def coarse_grids(X: np.ndarray, k_tip: int, levels: int) -> list[tuple[int, int]]:
    """``[(stride, k_tip), ...]`` of up to ``levels`` levels from the finest (stride 1): level ``l``'s
    nodes are ``X[::stride, ::stride, ::stride]`` (module notes for where coarsening stops)."""
    ni, nj, nk = (s - 1 for s in X.shape[:3])
    out = [(1, int(k_tip))]
    while len(out) < max(int(levels), 1):
        if ni % 4 or nj % 2 or nk % 2 or k_tip % 2 or min(ni // 2, nj // 2, nk // 2) < 4:
            break
        ni, nj, nk, k_tip = ni // 2, nj // 2, nk // 2, k_tip // 2
        out.append((2 * out[-1][0], k_tip))
    return out


@ti.kernel
def _restrict(f: ti.template(), c: ti.template(), phi: ti.f64):
    """``U_c = U_c^(0) = sum V_f U_f / sum V_f``, ``Ur = U_c``, ``P_c = sum R_f`` (``R_f`` holds the fine
    level's ``R* (+ P)``) and the coarse time term's source ``S_c = phi V_c U_c``."""
    ti.loop_config(serialize=ti.static(c.serial), block_dim=ti.static(c.bd_cols))
    for q in range(c.ni * c.nj):
        I = q // c.nj
        J = q - I * c.nj
        for K in range(c.nk):
            sU = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0])
            sR = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0])
            sV = 0.0
            for a in ti.static(range(2)):
                for b in ti.static(range(2)):
                    for d in ti.static(range(2)):
                        v = f.vol[2 * I + a, 2 * J + b, 2 * K + d]
                        sU += v * f.U[2 * I + a, 2 * J + b, 2 * K + d]
                        sR += f.R[2 * I + a, 2 * J + b, 2 * K + d]
                        sV += v
            Uc = sU / sV
            c.U[I, J, K] = Uc
            c.Ur[I, J, K] = Uc
            c.P[I, J, K] = sR
            c.Sn[I, J, K] = (phi * c.vol[I, J, K]) * Uc


@ti.kernel
def _forcing(c: ti.template()):
    """``P_c = sum R*_f - R_c(U_c^(0))`` (``R`` holds the coarse residual at the restricted state)."""
    for I in ti.grouped(c.U):
        c.P[I] = c.P[I] - c.R[I]


@ti.kernel
def _prolong(c: ti.template(), f: ti.template()):
    """``U_f += I (U_c - U_c^(0))``, trilinear between cell centres (module notes)."""
    nic, njc, nkc = c.ni, c.nj, c.nk
    ti.loop_config(serialize=ti.static(f.serial), block_dim=ti.static(f.bd_cols))
    for q in range(f.ni * f.nj):
        i = q // f.nj
        j = q - i * f.nj
        I = i // 2
        J = j // 2
        Ii = ti.select(i % 2 == 0, I - 1, I + 1)  # the coarse neighbour on the fine cell's side (periodic)
        if Ii < 0:
            Ii += nic
        if Ii >= nic:
            Ii -= nic
        Jj = ti.select(j % 2 == 0, J - 1, J + 1)
        if Jj < 0 or Jj >= njc:  # the wall, the cut or the far field: the cell's own
            Jj = J
        for k in range(f.nk):
            K = k // 2
            Kk = ti.select(k % 2 == 0, K - 1, K + 1)
            if Kk < 0 or Kk >= nkc:  # the symmetry plane or the far field
                Kk = K
            corr = (27.0 * (c.U[I, J, K] - c.Ur[I, J, K])
                    + 9.0 * (c.U[Ii, J, K] - c.Ur[Ii, J, K] + c.U[I, Jj, K] - c.Ur[I, Jj, K]
                             + c.U[I, J, Kk] - c.Ur[I, J, Kk])
                    + 3.0 * (c.U[Ii, Jj, K] - c.Ur[Ii, Jj, K] + c.U[Ii, J, Kk] - c.Ur[Ii, J, Kk]
                             + c.U[I, Jj, Kk] - c.Ur[I, Jj, Kk])
                    + (c.U[Ii, Jj, Kk] - c.Ur[Ii, Jj, Kk])) / 64.0
            f.U[i, j, k] = f.U[i, j, k] + corr


class Multigrid3D:
    """The levels of one grid and the FAS cycle over them (module notes).

    Parameters
    ----------
    X : ndarray
        The finest grid's nodes (as :class:`~benchsuite_plugins.flow.euler3d.kernels.Euler3DKernels`).
    k_tip : int
        Its first cut layer.
    levels : int
        Largest number of levels (1: the finest alone, no cycle).
    cycle : str
        ``"v"`` or ``"w"``.
    transparent_wall : bool
        As :class:`~benchsuite_plugins.flow.euler3d.kernels.Euler3DKernels`, on every level (the
        free-stream test).
    """

    def __init__(self, X: np.ndarray, k_tip: int, levels: int = 3, cycle: str = "v",
                 transparent_wall: bool = False) -> None:
        self.grids = coarse_grids(X, k_tip, levels)
        self.levels = [Euler3DKernels(np.ascontiguousarray(X[::s, ::s, ::s]), kt, coarse=s > 1,
                                      transparent_wall=transparent_wall) for s, kt in self.grids]
        self.fine = self.levels[0]
        self.gamma = {"v": 1, "w": 2}[cycle]
        self.post_sweeps = 1

    @property
    def n_levels(self) -> int:
        return len(self.levels)

    def _coarse(self):
        return zip(self.levels[1:], self.grids[1:])

    # --- settings and grid on every level ---------------------------------------------------------
    def set_dissipation(self, k2: float, k4: float, coarse_e2: float = 0.15) -> None:
        """JST on the finest level; first-order dissipation :math:`\\varepsilon^{(2)} \\geq` ``coarse_e2``
        and no fourth difference on the coarse ones."""
        self.fine.set_dissipation(k2, k4)
        for k in self.levels[1:]:
            k.set_dissipation(k2, 0.0, coarse_e2)

    def set_freestream(self, mach: float, alpha: float) -> np.ndarray:
        for k in self.levels:
            w = k.set_freestream(mach, alpha)
        return w

    def set_grid(self, X: np.ndarray) -> None:
        self.fine.set_grid(X)
        for k, (s, _) in self._coarse():
            k.set_grid(X[::s, ::s, ::s])

    def move_grid(self, X: np.ndarray) -> None:
        self.fine.move_grid(X)
        for k, (s, _) in self._coarse():
            k.move_grid(X[::s, ::s, ::s])

    def face_speeds(self, b0: float, b1: float, b2: float, inv_dt: float) -> None:
        for k in self.levels:
            k.face_speeds(b0, b1, b2, inv_dt)

    def take_bad(self) -> bool:
        return any([k.take_bad() for k in self.levels])

    # --- the cycle -----------------------------------------------------------------------------------
    def cycle(self, cfl: float, phi: float, inv_dt: float, coarse_cfl: float, level: int = 0) -> float:
        """One FAS cycle from ``level``; returns the RMS of the level's ``R*_rho / V`` at its first stage.

        Expects ``W``, ``U0 = U`` and ``dtau`` current on ``level`` and leaves them so."""
        k = self.levels[level]
        forced = level > 0
        own = cfl if level == 0 else coarse_cfl
        norm = k.pseudo_iteration(own, phi, inv_dt, forced)
        if level + 1 < len(self.levels):
            c = self.levels[level + 1]
            k.residual_fused(phi, inv_dt, int(forced))
            _restrict(k, c, phi)
            c.residual_fused(phi, inv_dt, 0)
            _forcing(c)
            c.primitives(1, coarse_cfl)
            for _ in range(self.gamma if level + 2 < len(self.levels) else 1):
                self.cycle(cfl, phi, inv_dt, coarse_cfl, level + 1)
            _prolong(c, k)
            k.primitives(1, own)
            if level == 0:
                for _ in range(self.post_sweeps):
                    k.pseudo_iteration(own, phi, inv_dt, forced)
        return norm
