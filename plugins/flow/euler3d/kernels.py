"""The cell-centred JST discretisation on a deforming O-H grid around a wing, as Taichi kernels.

Residual
--------
euler2d's residual (:mod:`benchsuite_plugins.flow.euler2d.kernels`, after Jameson, Schmidt & Turkel,
AIAA 81-1259, eqns 9-13; Blazek 2005, sec. 4.3.1) with a third direction: for cell
:math:`(i, j, k)` of volume :math:`V`,

.. math::
    V \\frac{dU}{dt} + R = 0, \\qquad
    R = \\sum_{d \\in \\{i, j, k\\}} \\hat H_{d+1/2} - \\hat H_{d-1/2}, \\qquad
    \\hat H_{i+1/2} = \\tfrac12 \\left[H(U_i) + H(U_{i+1})\\right]_{\\mathbf{S}, V_g} - d_{i+1/2},

    d_{i+1/2} = \\lambda_{i+1/2} \\left[\\varepsilon^{(2)} \\delta U
        - \\varepsilon^{(4)} \\left((U_{i+2} - U_{i-1}) - 3 \\, \\delta U\\right)\\right], \\qquad
    \\delta U = U_{i+1} - U_i,

    \\varepsilon^{(2)} = \\kappa^{(2)} \\max(\\nu_i, \\nu_{i+1}), \\quad
    \\varepsilon^{(4)} = \\max(0, \\kappa^{(4)} - \\varepsilon^{(2)}), \\quad
    \\lambda = |\\bar{\\mathbf{u}} \\cdot \\mathbf{S} - V_g| + \\bar a |\\mathbf{S}|,

with the pressure sensor :math:`\\nu` of each direction taken along that direction.  The kernels
compute the dissipation as :math:`\\lambda (\\varepsilon^{(2)} + 3 \\varepsilon^{(4)}) \\delta U - \\lambda
\\varepsilon^{(4)} (U_{i+2} - U_{i-1})`, with :math:`\\bar{\\mathbf{u}} \\cdot \\mathbf{S}` the mean of
the two cells' normal velocities of the fluxes: every term then changes sign exactly when the face
is computed from its other side, which the cut relies on.

Boundaries (explicit boundary faces; stencils past a boundary as noted)
-----------------------------------------------------------------------
``i`` periodic (node ``ni`` is node 0).

``j = 0``, cells ``k < k_tip``: the slip wall, flux :math:`(0, p \\mathbf{S}, p V_g)` with the wall
cell's pressure (the wall's own swept volume gives its normal velocity), no dissipation; across
it the stencil extrapolates :math:`U_{-1} = 2 U_0 - U_1` and the sensor takes :math:`p_{-1} = p_0`.

``j = 0``, cells ``k >= k_tip``: the cut (the zero-thickness sheet past the closed tip), an
interior face between cell ``(i, 0, k)`` and cell ``(ni - 1 - i, 0, k)``, whose ``j`` lines
continue into each other; the face is computed for ``i < ni / 2`` and its negative taken for the
partner, so the cut conserves bit for bit.

``j = nj`` and ``k = nk``: the characteristic far field
(:func:`~benchsuite_plugins.flow.euler3d.physics.farfield_state`), no dissipation; the stencil
extrapolates :math:`U_{n} = 2 U_{n-1} - U_{n-2}`, the sensor takes :math:`p_n = p_{n-1}`.

``k = 0``: the symmetry plane ``y = 0``, by ghost cells that are the mirror images of cells
``k = 0, 1`` (``rho v`` reversed): the face flux and dissipation are those of an interior face of
the mirrored full-span grid, which is what makes a half-span solution the half of a symmetric one.
The plane's nodes must stay on it (then its faces sweep no volume).

Moving, deforming grid: the geometric conservation law
------------------------------------------------------
The face swept-volume rates are computed from node positions at two time levels
(:mod:`~benchsuite_plugins.flow.euler3d.hexahedra`): each physical step keeps the volumes
:math:`\\delta V_f^{(m)}` that face ``f`` swept in the last three steps (:meth:`move_grid`), and
the swept-volume rate is their combination with the backward-difference weights of the time scheme
(:meth:`face_speeds`),

.. math::
    V_{g,f} = \\frac{1}{\\Delta t} \\sum_m b_m \\, \\delta V_f^{(m)}, \\qquad
    b = (1), \\; (\\tfrac32, -\\tfrac12), \\; (\\tfrac{11}{6}, -\\tfrac76, \\tfrac13)
    \\quad \\text{(BDF1, 2, 3)},

so that with :math:`\\sum_f \\pm \\delta V_f^{(m)} = V^{n+1-m} - V^{n-m}` (exact to round-off)

.. math::
    \\sum_f \\pm V_{g,f} = \\frac{1}{\\Delta t} \\left(\\phi V^{n+1} - \\sum_m c_m V^{n-m}\\right)

(BDF2: :math:`\\phi = \\tfrac32`, :math:`c = (2, -\\tfrac12)`), which is the discrete geometric
conservation law of the BDF scheme (Thomas & Lombard, AIAA J. 17(10), 1979; for BDF2 the
swept-volume form of Geuzaine, Grandmont & Farhat, J. Comput. Phys. 191, 2003): a uniform flow
makes every face flux :math:`U_\\infty (\\mathbf{u}_\\infty \\cdot \\mathbf{S}_f - V_{g,f})` plus
pressure terms that cancel by :math:`\\sum_f \\mathbf{S}_f = 0`, so the unsteady residual below
vanishes.  Node velocities with the midpoint normal would satisfy it only for a scheme whose time
derivative of the volume is the midpoint one (BDF1 with linear motion); swept volumes satisfy it
for any motion of the nodes.

Pseudo time
-----------
Dual time stepping with BDF in physical time as in euler2d, with the volumes of the time levels
(the grid deforms):

.. math::
    R^*(U) = R(U) + \\frac{1}{\\Delta t} \\left(\\phi V^{n+1} U - S^n\\right), \\qquad
    S^n = \\sum_m c_m V^{n-m} U^{n-m}

(:meth:`new_step`), marched to :math:`R^* = 0` by euler2d's five-stage hybrid scheme (Martinelli &
Jameson, AIAA 88-0414) with the physical-time term point-implicit (Melson, Sanetrik & Atkins, NASA
TM-107746),

.. math::
    U^{(k)} = U^{(0)} - \\frac{\\alpha_k \\, \\Delta\\tau R^*_k / V}{1 + \\alpha_k \\phi \\Delta\\tau / \\Delta t},

the dissipation evaluated at stages 1, 3, 5 and blended with :math:`\\beta`, and local pseudo-time
steps :math:`\\Delta\\tau = \\mathrm{CFL} \\, V / (\\Lambda_i + \\Lambda_j + \\Lambda_k)`,
:math:`\\Lambda_d = |\\mathbf{u} \\cdot \\bar{\\mathbf{S}}_d - \\bar V_{g,d}| + a |\\bar{\\mathbf{S}}_d|` with
:math:`\\bar{\\mathbf{S}}_d` the mean of the cell's two faces of direction ``d``.  Implicit residual
smoothing is :meth:`Euler3DKernels.stage`'s ``smooth``; for the FAS multigrid
(:mod:`~benchsuite_plugins.flow.euler3d.multigrid`) a coarse level (``coarse=True``) holds the forcing
``P`` that ``forced`` calls add to :math:`R^*`, and :meth:`set_dissipation`'s floor of
:math:`\\varepsilon^{(2)}` gives it the first-order dissipation.

Layout and loops
----------------
Nodes ``X[i, j, k]`` of shape ``(ni + 1, nj + 1, nk + 1)``; cells ``(ni, nj, nk)``, ``k`` fastest in
memory.  Faces ``Si[i, j, k]`` between cells ``i`` and ``i + 1`` (``+i`` normal), ``Sj[i, J, k]``
below cell ``J`` (``J = 0`` wall or cut, ``J = nj`` far field), ``Sk[i, j, K]`` below cell ``K``
(``K = 0`` symmetry, ``K = nk`` far field).  Every loop is a parallel loop over the columns
``(i, j)`` (or ``(i, J)``) with an inner loop over ``k``, contiguous in memory: flat ``ti.ndrange`` loops over the
cells (two integer divisions a cell for the indices, each face loop branching per cell) took
16.8 ms for the benchmark's residual, the column loops 9.7 ms (one thread, one run each on the
loaded 2-core machine).
:meth:`Euler3DKernels.residual_fused` is three loops in one kernel:

1. the primitive variables ``W``;
2. the pressure sensors of each direction, ``nu`` (each cell's once: the faces took two each);
3. the faces and sums, as euler2d's column passes: each task takes a contiguous run of ``i`` planes
   and first computes the faces ``i0 - 1/2`` of its first plane into its carried buffer ``hI``;
   then for each column ``(i, j)``, (a) at ``j = 0`` the wall or cut faces into the carried buffer
   ``hJ``, (b) the column's ``k`` faces into ``Fk`` (the symmetry plane and far field peeled off the
   inner loop), (c) for each cell, its ``i + 1/2`` and ``j + 1/2`` faces, the sum of its six faces
   with the ``i - 1/2`` and ``j - 1/2`` ones taken from ``hI`` and ``hJ``, and the new faces carried
   on.

Every face is computed once (the cut's once per pair of cells).  :meth:`Euler3DKernels.stage` keeps
the separate face loops, flux and dissipation stored apart (the dissipation is blended), the ``k``
faces of a column followed by the update of its cells, then a loop for ``W`` (and at the last stage
``dtau``): the stage is not yet a benchmark target, and the solver's implicit residual smoothing
will reshape it.

Performance
-----------
On the benchmark's grid (96 x 32 x 32 cells; ``tests/benchmarks/test_euler3d_bench.py``), Taichi on
one thread: median 5.5-6.1 ms a residual, **16-18 M cells/s**, against 175-230 ms for the numpy
reference, **33-38x** (three runs at 2744861 and a534c58, load average 0.8-2.4 on this 2-vCPU Xeon
guest; under the load of other jobs, 5-10, the same benchmark gave 10.8 M cells/s and 31x).
Valgrind's instruction counts (the load made timings of a few per cent meaningless) decided the
layout: the residual as separate face loops storing ``Fi, Fj, Fk`` and a loop summing them took
563 instructions a cell, the column passes of loop 3 545; branch-free selection of the ``j``
stencil's outer states 571 against 563 with branches (kept: the branches are per column); a
structure-of-arrays layout of every vector field about 840 (Taichi addresses each component apart
and LLVM did not vectorise across cells), so the state stays an array of 5-vectors.  Counted from the
code, the residual is about 330 flops a cell (three faces of about 90, three sensors, the primitive
variables and the sums; euler2d's is 215), so 1.65 instructions a flop; the LLVM IR has not been
read to see how the 5-vectors are packed.
"""


import numpy as np
import taichi as ti

# dimension-independent Taichi set-up and task sizing, shared with euler2d for now
from benchsuite_plugins.flow.fv.jst import (
    RK5_ALPHA,
    RK5_BETA,
    SERIAL_CELLS,
    TASKS_PER_THREAD,
    line_smoothing_factors,
    task_size,
)
from benchsuite_plugins.flow.fv.taichi_setup import ensure_taichi, taichi_threads
from benchsuite_plugins.flow.euler3d.hexahedra import hex_volume, quad_vector
from benchsuite_plugins.flow.euler3d.physics import (
    GAMMA,
    ale_flux,
    farfield_state,
    freestream,
    mirror_y,
    pressure_sensor,
    primitive,
    vec3,
    vec5,
)

__all__ = ["BDF_SWEPT_WEIGHTS", "Euler3DKernels"]

# b_m of the face speeds (module notes) and (phi, c_1, c_2, c_3) of the BDF source, by order
BDF_SWEPT_WEIGHTS = {1: (1.0, 0.0, 0.0), 2: (1.5, -0.5, 0.0), 3: (11.0 / 6.0, -7.0 / 6.0, 1.0 / 3.0)}
BDF_COEFFICIENTS = {1: (1.0, 1.0, 0.0, 0.0), 2: (1.5, 2.0, -0.5, 0.0), 3: (11.0 / 6.0, 3.0, -1.5, 1.0 / 3.0)}


class FoldedCellError(ValueError):
    """A grid with a cell of zero or negative volume (folded by a deformation, or left-handed)."""


@ti.data_oriented
class Euler3DKernels:
    """Fields and kernels of the discretisation on one O-H grid (module notes).

    Parameters
    ----------
    X : ndarray, shape (ni + 1, nj + 1, nk + 1, 3)
        Node coordinates (``X[ni] == X[0]``); ``ni`` even; right-handed (positive volumes).
    k_tip : int
        First spanwise cell layer whose ``j = 0`` face is the cut (``nk``: no cut).
    transparent_wall : bool
        Replace the slip wall by a characteristic far field (only for the free-stream test).
    top_symmetry : bool
        Make the last spanwise face ``k = nk`` a second symmetry plane instead of the far field: a
        slab between two mirror planes, whose flow is two-dimensional (the 2D validation).
    serial : bool, optional
        Run every loop on the calling thread (default: grids under euler2d's ``SERIAL_CELLS``,
        or Taichi on one thread).
    coarse : bool
        A multigrid coarse level (:mod:`~benchsuite_plugins.flow.euler3d.multigrid`): it holds the
        forcing ``P`` and the restricted state ``Ur`` of the FAS cycle (the finest level does not).
    """

    def __init__(self, X: np.ndarray, k_tip: int, transparent_wall: bool = False, serial=None,
                 top_symmetry: bool = False, coarse: bool = False):
        ensure_taichi()
        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim != 4 or X.shape[-1] != 3 or min(X.shape[:3]) < 5:
            raise ValueError(f"euler3d: nodes must have shape (ni+1, nj+1, nk+1, 3) with ni, nj, nk >= 4, "
                             f"got {X.shape}")
        ni, nj, nk = (s - 1 for s in X.shape[:3])
        if ni % 2 or not np.array_equal(X[0], X[-1]):
            raise ValueError("euler3d: i must be periodic (X[ni] == X[0]) with ni even (the cut pairs i, ni-1-i)")
        if not 0 <= int(k_tip) <= nk:
            raise ValueError(f"euler3d: k_tip {k_tip} outside 0..{nk}")
        self.top_symmetry = int(bool(top_symmetry))
        self._check_topology(X, int(k_tip))
        self.ni, self.nj, self.nk, self.k_tip = ni, nj, nk, int(k_tip)
        self.n_cells = ni * nj * nk
        threads = taichi_threads() or 1
        self.serial = bool(self.n_cells < SERIAL_CELLS or threads == 1) if serial is None else bool(serial)
        self.bd = task_size(self.n_cells, TASKS_PER_THREAD * threads)
        self.bd_cols = task_size(ni * nj, TASKS_PER_THREAD * threads)
        self.transparent_wall = int(bool(transparent_wall))
        V3 = lambda shape: ti.Vector.field(3, ti.f64, shape=shape)  # noqa: E731
        V5 = lambda shape: ti.Vector.field(5, ti.f64, shape=shape)  # noqa: E731
        S = lambda shape: ti.field(ti.f64, shape=shape)  # noqa: E731
        cells, fi, fj, fk = (ni, nj, nk), (ni, nj, nk), (ni, nj + 1, nk), (ni, nj, nk + 1)
        self.X, self.Xnew = V3(X.shape[:3]), V3(X.shape[:3])
        self.Si, self.Li, self.Vi, self.dVi = V3(fi), S(fi), S(fi), V3(fi)
        self.Sj, self.Lj, self.Vj, self.dVj = V3(fj), S(fj), S(fj), V3(fj)
        self.Sk, self.Lk, self.Vk, self.dVk = V3(fk), S(fk), S(fk), V3(fk)
        self.vol, self.dtau = S(cells), S(cells)
        self.nu = V3(cells)  # pressure sensors along i, j, k
        self.vn, self.vnm1, self.vnm2 = S(cells), S(cells), S(cells)
        self.U, self.U0, self.W, self.R, self.Dc, self.Sn = (V5(cells) for _ in range(6))
        self.Un, self.Unm1, self.Unm2 = V5(cells), V5(cells), V5(cells)
        forcing = cells if coarse else (1, 1, 1)  # the FAS cycle's fields, read only by forced calls
        self.P, self.Ur = V5(forcing), V5(forcing)
        self.Fi, self.Fj, self.Fk = V5(fi), V5(fj), V5(fk)  # face flux (minus dissipation in the residual)
        self.Di, self.Dj, self.Dk = V5(fi), V5(fj), V5(fk)  # face dissipation (stages)
        # the residual's carried faces: each task's i - 1/2 faces of its plane and j - 1/2 faces of its column
        self.n_tasks = 1 if self.serial else min(threads, ni)
        self.hI, self.hJ = V5((self.n_tasks, nj, nk)), V5((self.n_tasks, nk))
        self.Winf = ti.Vector.field(5, ti.f64, shape=())
        self.par = S((6,))  # k2, k4, the residual smoothing's eps_i, eps_j, eps_k, and the floor of eps2
        self.cpi, self.invi = S((ni,)), S((ni,))  # the smoothing lines' Thomas factors
        self.cpj, self.invj = S((nj,)), S((nj,))
        self.cpk, self.invk = S((nk,)), S((nk,))
        self.bad = ti.field(ti.i32, shape=())
        self.set_grid(X)
        self.set_dissipation(0.5, 1.0 / 32.0)
        self.set_smoothing(0.0, 0.0, 0.0)

    # --- parameters and grid ----------------------------------------------------------------
    def _check_topology(self, X: np.ndarray, k_tip: int) -> None:
        """What the boundary treatment relies on: the cut's nodes coincide (``X[ni - i, 0, k] == X[i, 0, k]``
        for the node layers ``k >= k_tip`` of cut cells) and the symmetry plane's nodes lie in one plane
        ``y = const`` (``y = 0`` in the agreed layout; the mirror ghosts reverse ``rho v``)."""
        ni, nk = X.shape[0] - 1, X.shape[2] - 1
        if k_tip < nk and not np.array_equal(X[::-1, 0, k_tip:], X[:, 0, k_tip:]):
            raise ValueError(f"euler3d: the cut's nodes X[ni - i, 0, k] and X[i, 0, k] differ for some k >= k_tip "
                             f"= {k_tip} (ni = {ni})")
        if np.any(X[:, :, 0, 1] != X[0, 0, 0, 1]):
            raise ValueError("euler3d: the symmetry plane's nodes (k = 0) must lie in the plane y = 0")
        if self.top_symmetry and np.any(X[:, :, -1, 1] != X[0, 0, -1, 1]):
            raise ValueError("euler3d: the second symmetry plane's nodes (k = nk) must lie in one plane y = const")

    def set_dissipation(self, k2: float, k4: float, e2_min: float = 0.0) -> None:
        """JST coefficients :math:`\\kappa^{(2)}, \\kappa^{(4)}`, and a floor ``e2_min`` of
        :math:`\\varepsilon^{(2)}` (a multigrid coarse level's first-order dissipation; 0 on the finest,
        where the floor changes no bit: the sensor is never negative)."""
        self.par[0] = float(k2)
        self.par[1] = float(k4)
        self.par[5] = float(e2_min)

    def set_smoothing(self, eps_i: float, eps_j: float, eps_k: float) -> None:
        """Implicit residual smoothing coefficients along ``i``, ``j`` and ``k`` (0 switches a
        direction off; module notes)."""
        self.eps = (max(float(eps_i), 0.0), max(float(eps_j), 0.0), max(float(eps_k), 0.0))
        for d, (n, cp, inv) in enumerate(((self.ni, self.cpi, self.invi), (self.nj, self.cpj, self.invj),
                                          (self.nk, self.cpk, self.invk))):
            self.par[2 + d] = self.eps[d]
            c, v = line_smoothing_factors(n, self.eps[d])
            cp.from_numpy(c)
            inv.from_numpy(v)

    def set_freestream(self, mach: float, alpha: float, beta: float = 0.0) -> np.ndarray:
        """Free stream (:func:`~benchsuite_plugins.flow.euler3d.physics.freestream`); returns it."""
        w = freestream(mach, alpha, beta)
        self.Winf[None] = w
        return w

    def set_grid(self, X: np.ndarray) -> None:
        """Place the grid at ``X`` at rest: geometry, no swept volumes, past volumes the current one."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        self._check_topology(X, self.k_tip)
        self.X.from_numpy(X)
        self._geometry()
        self._check_volumes("the grid")
        for f in (self.dVi, self.dVj, self.dVk):
            f.fill(0.0)
        for f in (self.Vi, self.Vj, self.Vk):
            f.fill(0.0)
        for f in (self.vn, self.vnm1, self.vnm2):
            f.copy_from(self.vol)

    def move_grid(self, X: np.ndarray) -> None:
        """Move the nodes to ``X``: the volumes the faces sweep go into the history ``dV`` (the older
        ones shift), then the geometry of the new position (module notes)."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        self._check_topology(X, self.k_tip)
        self.Xnew.from_numpy(X)
        self._sweep()
        self.X.copy_from(self.Xnew)
        self._geometry()
        self._check_volumes("the moved grid")

    def _check_volumes(self, what: str) -> None:
        """A folded (or left-handed) cell is an error naming the cell and its volume, never a run
        that goes on with a negative volume; the solver adds the step and the modal amplitudes."""
        vol = self.vol.to_numpy()
        if not vol.min() > 0.0:
            cell = np.unravel_index(int(np.argmin(vol)), vol.shape)
            raise FoldedCellError(f"euler3d: {what} folds cell (i, j, k) = {tuple(int(c) for c in cell)} "
                                  f"(volume {vol.min():.3e}; {int(np.sum(vol <= 0))} cells not positive)")

    @ti.kernel
    def face_speeds(self, b0: ti.f64, b1: ti.f64, b2: ti.f64, inv_dt: ti.f64):
        """Swept-volume rates
        :math:`V_g = (b_0 \\delta V^{(0)} + b_1 \\delta V^{(1)} + b_2 \\delta V^{(2)}) / \\Delta t`
        of every face (``BDF_SWEPT_WEIGHTS``; module notes)."""
        b = vec3(b0, b1, b2) * inv_dt
        for I in ti.grouped(self.Vi):
            self.Vi[I] = b.dot(self.dVi[I])
        for I in ti.grouped(self.Vj):
            self.Vj[I] = b.dot(self.dVj[I])
        for I in ti.grouped(self.Vk):
            self.Vk[I] = b.dot(self.dVk[I])

    @ti.kernel
    def _geometry(self):
        for i, j, k in self.Si:
            S = quad_vector(self.X[i + 1, j, k], self.X[i + 1, j + 1, k], self.X[i + 1, j + 1, k + 1],
                            self.X[i + 1, j, k + 1])
            self.Si[i, j, k] = S
            self.Li[i, j, k] = S.norm()
        for i, j, k in self.Sj:
            S = quad_vector(self.X[i, j, k], self.X[i, j, k + 1], self.X[i + 1, j, k + 1], self.X[i + 1, j, k])
            self.Sj[i, j, k] = S
            self.Lj[i, j, k] = S.norm()
        for i, j, k in self.Sk:
            S = quad_vector(self.X[i, j, k], self.X[i + 1, j, k], self.X[i + 1, j + 1, k], self.X[i, j + 1, k])
            self.Sk[i, j, k] = S
            self.Lk[i, j, k] = S.norm()
        X = ti.static(self.X)
        for i, j, k in self.vol:
            self.vol[i, j, k] = hex_volume(X[i, j, k], X[i + 1, j, k], X[i, j + 1, k], X[i + 1, j + 1, k],
                                           X[i, j, k + 1], X[i + 1, j, k + 1], X[i, j + 1, k + 1],
                                           X[i + 1, j + 1, k + 1])

    @ti.kernel
    def _sweep(self):
        A = ti.static(self.X)
        B = ti.static(self.Xnew)
        for i, j, k in self.dVi:  # hexahedron (t, j, k) over the face at node plane i + 1
            I = i + 1
            dv = hex_volume(A[I, j, k], B[I, j, k], A[I, j + 1, k], B[I, j + 1, k],
                            A[I, j, k + 1], B[I, j, k + 1], A[I, j + 1, k + 1], B[I, j + 1, k + 1])
            self.dVi[i, j, k] = vec3(dv, self.dVi[i, j, k][0], self.dVi[i, j, k][1])
        for i, j, k in self.dVj:  # hexahedron (t, k, i)
            dv = hex_volume(A[i, j, k], B[i, j, k], A[i, j, k + 1], B[i, j, k + 1],
                            A[i + 1, j, k], B[i + 1, j, k], A[i + 1, j, k + 1], B[i + 1, j, k + 1])
            self.dVj[i, j, k] = vec3(dv, self.dVj[i, j, k][0], self.dVj[i, j, k][1])
        for i, j, k in self.dVk:  # hexahedron (t, i, j)
            dv = hex_volume(A[i, j, k], B[i, j, k], A[i + 1, j, k], B[i + 1, j, k],
                            A[i, j + 1, k], B[i, j + 1, k], A[i + 1, j + 1, k], B[i + 1, j + 1, k])
            self.dVk[i, j, k] = vec3(dv, self.dVk[i, j, k][0], self.dVk[i, j, k][1])

    # --- state helpers ----------------------------------------------------------------------
    @ti.kernel
    def fill(self, rho: ti.f64, u: ti.f64, v: ti.f64, w: ti.f64, p: ti.f64):
        """A uniform state ``(rho, u, v, w, p)`` in every cell."""
        for I in ti.grouped(self.U):
            self.U[I] = vec5(rho, rho * u, rho * v, rho * w, p / (GAMMA - 1.0) + 0.5 * rho * (u * u + v * v + w * w))

    @ti.kernel
    def new_step(self, c1: ti.f64, c2: ti.f64, c3: ti.f64, extrapolate: ti.i32):
        """Start of a physical step, before :meth:`move_grid`: the time levels shift (``U^n = U``,
        ``V^n = V`` of the grid still at ``t_n``, ...), the BDF source is
        :math:`S^n = c_1 V^n U^n + c_2 V^{n-1} U^{n-1} + c_3 V^{n-2} U^{n-2}` (``BDF_COEFFICIENTS``), and
        with ``extrapolate`` the initial guess :math:`U = 2 U^n - U^{n-1}`."""
        for I in ti.grouped(self.U):
            U0 = self.U[I]
            U1 = self.Un[I]
            self.Unm2[I] = self.Unm1[I]
            self.Unm1[I] = U1
            self.Un[I] = U0
            self.vnm2[I] = self.vnm1[I]
            self.vnm1[I] = self.vn[I]
            self.vn[I] = self.vol[I]
            self.Sn[I] = (c1 * self.vn[I]) * U0 + (c2 * self.vnm1[I]) * U1 + (c3 * self.vnm2[I]) * self.Unm2[I]
            if extrapolate:
                self.U[I] = 2.0 * U0 - U1

    # --- primitive variables and the pseudo-time step -----------------------------------------
    @ti.kernel
    def primitives(self, compute_dt: ti.i32, cfl: ti.f64):
        """``W = (u, v, w, p, a)`` per cell; with ``compute_dt`` also ``U0 = U`` and the local
        pseudo-time step (module notes)."""
        self._primitive_loop(compute_dt, cfl, True)

    @ti.func
    def _primitive_loop(self, compute_dt, cfl, checked: ti.template()):
        """``W`` of every cell; ``checked``: also the check for negative density or pressure and, with
        ``compute_dt``, ``U0 = U`` and ``dtau`` (without, the loop is ``W = primitive(U)`` alone, which
        the compiler vectorises across cells)."""
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for c in range(self.ni * self.nj):
            i = c // self.nj
            j = c - i * self.nj
            for k in range(self.nk):
                if ti.static(checked):
                    self._primitive_cell(i, j, k, compute_dt, cfl)
                    if compute_dt:
                        self.U0[i, j, k] = self.U[i, j, k]
                else:
                    self.W[i, j, k] = primitive(self.U[i, j, k])

    @ti.func
    def _primitive_cell(self, i, j, k, compute_dt, cfl):
        Uc = self.U[i, j, k]
        W = primitive(Uc)
        self.W[i, j, k] = W
        if Uc[0] <= 0.0 or W[3] <= 0.0 or not (Uc[0] == Uc[0]):
            self.bad[None] = 1
        if compute_dt:
            im = ti.select(i > 0, i - 1, self.ni - 1)
            q = vec3(W[0], W[1], W[2])
            lam = (self._lambda(q, W[4], self.Si[im, j, k] + self.Si[i, j, k], self.Vi[im, j, k] + self.Vi[i, j, k])
                   + self._lambda(q, W[4], self.Sj[i, j, k] + self.Sj[i, j + 1, k],
                                  self.Vj[i, j, k] + self.Vj[i, j + 1, k])
                   + self._lambda(q, W[4], self.Sk[i, j, k] + self.Sk[i, j, k + 1],
                                  self.Vk[i, j, k] + self.Vk[i, j, k + 1]))
            self.dtau[i, j, k] = cfl * self.vol[i, j, k] / lam

    @ti.func
    def _lambda(self, q, a, S2, V2):
        """Spectral radius :math:`|\\mathbf{u} \\cdot \\bar{\\mathbf{S}} - \\bar V_g| + a |\\bar{\\mathbf{S}}|` from
        the sums ``S2, V2`` of a cell's two opposite faces."""
        return 0.5 * (ti.abs(q.dot(S2) - V2) + a * S2.norm())

    # --- faces --------------------------------------------------------------------------------
    @ti.func
    def _central(self, U0, W0, U1, W1, S, Vg):
        return 0.5 * (ale_flux(U0, W0, S, Vg) + ale_flux(U1, W1, S, Vg))

    @ti.func
    def _diss(self, Um, U0, U1, Upp, W0, W1, S, Vg, L, nu0, nu1):
        """JST dissipation through the face between ``U0`` and ``U1`` (``Um, Upp`` the outer states)."""
        e2 = ti.max(self.par[0] * ti.max(nu0, nu1), self.par[5])
        e4 = ti.max(0.0, self.par[1] - e2)
        # the normal velocities as ale_flux writes them, so that the compiler computes them once a face
        qs0 = W0[0] * S[0] + W0[1] * S[1] + W0[2] * S[2]
        qs1 = W1[0] * S[0] + W1[1] * S[1] + W1[2] * S[2]
        lam = ti.abs(0.5 * (qs0 + qs1) - Vg) + 0.5 * (W0[4] + W1[4]) * L
        # e2 dU - e4 ((Upp - Um) - 3 dU), gathered
        return (lam * (e2 + 3.0 * e4)) * (U1 - U0) - (lam * e4) * (Upp - Um)

    @ti.func
    def _store(self, Fb: ti.template(), Db: ti.template(), I, F, D, split: ti.template()):
        if ti.static(split):
            Fb[I] = F
            Db[I] = D
        else:
            Fb[I] = F - D

    @ti.func
    def _p(self, i, j, k):
        return self.W[i, j, k][3]

    @ti.func
    def _sensors(self, active):
        """The JST pressure sensors of every cell along ``i`` (periodic), ``j`` (across the cut at
        ``j = 0`` for ``k >= k_tip``, else :math:`p_{-1} = p_0`; :math:`p_{nj} = p_{nj - 1}`) and ``k`` (the
        mirror ghost's pressure is :math:`p_0`; :math:`p_{nk} = p_{nk - 1}`) into ``nu`` (when ``active``)."""
        ni, nj, nk = self.ni, self.nj, self.nk
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for c in range(ni * nj):
            i = c // nj
            j = c - i * nj
            im = ti.select(i > 0, i - 1, ni - 1)
            ip = ti.select(i < ni - 1, i + 1, 0)
            jp = ti.min(j + 1, nj - 1)
            for k in range(nk * active):
                p0 = self._p(i, j, k)
                pjm = p0
                if j > 0:
                    pjm = self._p(i, j - 1, k)
                elif k >= self.k_tip:
                    pjm = self._p(ni - 1 - i, 0, k)
                self.nu[i, j, k] = vec3(pressure_sensor(self._p(im, j, k), p0, self._p(ip, j, k)),
                                        pressure_sensor(pjm, p0, self._p(i, jp, k)),
                                        pressure_sensor(self._p(i, j, ti.max(k - 1, 0)), p0,
                                                        self._p(i, j, ti.min(k + 1, nk - 1))))

    @ti.func
    def _face(self, Um, U0, W0, U1, W1, Upp, S, Vg, L, nu0, nu1, diss):
        """Central flux ``F`` and (``diss``) JST dissipation ``D`` through the face of normal ``S`` between
        the states ``U0, U1`` (``Um, Upp`` the stencil's outer ones, ``nu0, nu1`` the cells' sensors)."""
        F = self._central(U0, W0, U1, W1, S, Vg)
        D = vec5(0.0)
        if diss:
            D = self._diss(Um, U0, U1, Upp, W0, W1, S, Vg, L, nu0, nu1)
        return F, D

    @ti.func
    def _i_face(self, i, j, k, diss):
        """Face ``i + 1/2`` of cell ``(i, j, k)`` (periodic stencil)."""
        ni = self.ni
        im = ti.select(i > 0, i - 1, ni - 1)
        ip = ti.select(i < ni - 1, i + 1, 0)
        ipp = ti.select(ip < ni - 1, ip + 1, 0)
        return self._face(self.U[im, j, k], self.U[i, j, k], self.W[i, j, k], self.U[ip, j, k], self.W[ip, j, k],
                          self.U[ipp, j, k], self.Si[i, j, k], self.Vi[i, j, k], self.Li[i, j, k],
                          self.nu[i, j, k][0], self.nu[ip, j, k][0], diss)

    @ti.func
    def _cut_face(self, i, k, diss):
        """Flux and dissipation through the cut below cell ``(i, 0, k)``, ``i < ni / 2``, from its partner
        ``(ni - 1 - i, 0, k)``."""
        ia = self.ni - 1 - i
        return self._face(self.U[ia, 1, k], self.U[ia, 0, k], self.W[ia, 0, k], self.U[i, 0, k], self.W[i, 0, k],
                          self.U[i, 1, k], self.Sj[i, 0, k], self.Vj[i, 0, k], self.Lj[i, 0, k],
                          self.nu[ia, 0, k][1], self.nu[i, 0, k][1], diss)

    @ti.func
    def _j_face(self, i, J, k, diss):
        """Face ``J`` below cell ``(i, J, k)``: the wall or the cut (``J = 0``; the cut computed once per
        pair of cells, for ``i < ni / 2``, and its negative taken for the partner), the far field
        (``J = nj``), or an interior face, whose stencil past the wall extrapolates, past the cut takes
        the partner column and past the far field extrapolates."""
        ni, nj = self.ni, self.nj
        F = vec5(0.0)
        D = vec5(0.0)
        if J == 0:
            if k >= self.k_tip:
                if i < ni // 2:
                    F, D = self._cut_face(i, k, diss)
                else:
                    F, D = self._cut_face(ni - 1 - i, k, diss)
                    F = -F
                    D = -D
            else:
                F = self._wall_flux(i, k)
        elif J == nj:
            F = self._farfield_flux(self.U[i, nj - 1, k], self.W[i, nj - 1, k], self.Sj[i, J, k], self.Lj[i, J, k],
                                    self.Vj[i, J, k])
        else:
            U0 = self.U[i, J - 1, k]
            U1 = self.U[i, J, k]
            Um = vec5(0.0)
            Upp = vec5(0.0)
            if diss:
                if J >= 2:
                    Um = self.U[i, J - 2, k]
                elif k >= self.k_tip:
                    Um = self.U[ni - 1 - i, 0, k]
                else:
                    Um = 2.0 * U0 - U1
                if J + 1 < nj:
                    Upp = self.U[i, J + 1, k]
                else:
                    Upp = 2.0 * U1 - U0
            F, D = self._face(Um, U0, self.W[i, J - 1, k], U1, self.W[i, J, k], Upp, self.Sj[i, J, k],
                              self.Vj[i, J, k], self.Lj[i, J, k], self.nu[i, J - 1, k][1], self.nu[i, J, k][1], diss)
        return F, D

    @ti.func
    def _i_faces(self, diss, split: ti.template()):
        """All ``i`` faces into ``Fi`` (and ``Di``), column by column."""
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for c in range(self.ni * self.nj):
            i = c // self.nj
            j = c - i * self.nj
            for k in range(self.nk):
                F, D = self._i_face(i, j, k, diss)
                self._store(self.Fi, self.Di, (i, j, k), F, D, split)

    @ti.func
    def _j_faces(self, diss, split: ti.template()):
        """All ``j`` faces into ``Fj`` (and ``Dj``), column by column ``(i, J)``."""
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for c in range(self.ni * (self.nj + 1)):
            i = c // (self.nj + 1)
            J = c - i * (self.nj + 1)
            for k in range(self.nk):
                F, D = self._j_face(i, J, k, diss)
                self._store(self.Fj, self.Dj, (i, J, k), F, D, split)

    @ti.func
    def _wall_flux(self, i, k):
        """Slip wall below cell ``(i, 0, k)``: :math:`(0, p \\mathbf{S}, p V_g)` (or, transparent, the far field)."""
        S = self.Sj[i, 0, k]
        Vg = self.Vj[i, 0, k]
        U0 = self.U[i, 0, k]
        W0 = self.W[i, 0, k]
        F = vec5(0.0)
        if self.transparent_wall:
            Ub = farfield_state(U0, W0, -S, self.Lj[i, 0, k], -Vg, self.Winf[None])
            F = ale_flux(Ub, primitive(Ub), S, Vg)
        else:
            p = W0[3]
            F = vec5(0.0, p * S[0], p * S[1], p * S[2], p * Vg)
        return F

    @ti.func
    def _farfield_flux(self, U0, W0, S, L, Vg):
        Ub = farfield_state(U0, W0, S, L, Vg, self.Winf[None])
        return ale_flux(Ub, primitive(Ub), S, Vg)

    @ti.func
    def _k_face(self, i, j, K, Um, U0, W0, U1, W1, Upp, nu0, nu1, diss, split: ti.template()):
        """Face ``K`` of column ``(i, j)`` between the states ``U0, U1`` (``Um, Upp`` the stencil's outer ones)."""
        F, D = self._face(Um, U0, W0, U1, W1, Upp, self.Sk[i, j, K], self.Vk[i, j, K], self.Lk[i, j, K], nu0, nu1,
                          diss)
        self._store(self.Fk, self.Dk, (i, j, K), F, D, split)

    @ti.func
    def _k_column(self, i, j, diss, split: ti.template()):
        """The ``k`` faces of column ``(i, j)``: those whose stencil lies inside the grid in one loop, then
        the symmetry plane and the face above it (mirror ghosts), the last interior face (extrapolated
        outer state) and the far field."""
        nk = self.nk
        U = ti.static(self.U)
        W = ti.static(self.W)
        nu = ti.static(self.nu)
        for K in range(2, nk - 1):
            self._k_face(i, j, K, U[i, j, K - 2], U[i, j, K - 1], W[i, j, K - 1], U[i, j, K], W[i, j, K],
                         U[i, j, K + 1], nu[i, j, K - 1][2], nu[i, j, K][2], diss, split)
        U0 = U[i, j, 0]
        W0 = W[i, j, 0]
        G0 = mirror_y(U0)
        WG0 = vec5(W0[0], -W0[1], W0[2], W0[3], W0[4])
        n0 = nu[i, j, 0][2]
        self._k_face(i, j, 0, mirror_y(U[i, j, 1]), G0, WG0, U0, W0, U[i, j, 1], n0, n0, diss, split)
        self._k_face(i, j, 1, G0, U0, W0, U[i, j, 1], W[i, j, 1], U[i, j, 2], n0, nu[i, j, 1][2], diss, split)
        Ua = U[i, j, nk - 2]
        Ub = U[i, j, nk - 1]
        Wb = W[i, j, nk - 1]
        nb = nu[i, j, nk - 1][2]
        if ti.static(self.top_symmetry):  # the slab's second symmetry plane: mirror ghosts as at k = 0
            Gb = mirror_y(Ub)
            self._k_face(i, j, nk - 1, U[i, j, nk - 3], Ua, W[i, j, nk - 2], Ub, Wb, Gb, nu[i, j, nk - 2][2], nb,
                         diss, split)
            self._k_face(i, j, nk, Ua, Ub, Wb, Gb, vec5(Wb[0], -Wb[1], Wb[2], Wb[3], Wb[4]), mirror_y(Ua), nb, nb,
                         diss, split)
        else:
            self._k_face(i, j, nk - 1, U[i, j, nk - 3], Ua, W[i, j, nk - 2], Ub, Wb, 2.0 * Ub - Ua,
                         nu[i, j, nk - 2][2], nb, diss, split)
            F = self._farfield_flux(Ub, Wb, self.Sk[i, j, nk], self.Lk[i, j, nk], self.Vk[i, j, nk])
            self._store(self.Fk, self.Dk, (i, j, nk), F, vec5(0.0), split)

    @ti.func
    def _face_sum(self, Fi: ti.template(), Fj: ti.template(), Fk: ti.template(), i, j, k):
        im = ti.select(i > 0, i - 1, self.ni - 1)
        return (Fi[i, j, k] - Fi[im, j, k] + Fj[i, j + 1, k] - Fj[i, j, k] + Fk[i, j, k + 1] - Fk[i, j, k])

    # --- residual --------------------------------------------------------------------------
    def residual(self) -> None:
        """The residual ``R(U)`` into ``self.R`` (no time term)."""
        self.residual_fused(0.0, 0.0, 0)

    @ti.kernel
    def residual_fused(self, phi: ti.f64, inv_dt: ti.f64, forced: ti.i32):
        """``R*(U) = R(U) + (phi V U - S^n) / dt`` (``forced``: ``+ P``) into ``R``: the primitive
        variables, the sensors, the passes over runs of ``i`` planes that compute each face once and sum
        each cell's (module notes)."""
        self._primitive_loop(0, 0.0, False)
        self._sensors(True)
        ni, nj, nk = self.ni, self.nj, self.nk
        ti.loop_config(serialize=ti.static(self.serial), block_dim=1)
        for t in range(self.n_tasks):  # a contiguous run of i planes per task
            i0 = self._first_plane(t)
            for j, k in ti.ndrange(nj, nk):  # the faces i0 - 1/2 (periodic)
                F, D = self._i_face(ti.select(i0 > 0, i0 - 1, ni - 1), j, k, True)
                self.hI[t, j, k] = F - D
            for i in range(i0, self._first_plane(t + 1)):
                for j in range(nj):
                    if j == 0:
                        for k in range(nk):
                            F, D = self._j_face(i, 0, k, True)
                            self.hJ[t, k] = F - D
                    self._k_column(i, j, True, False)
                    for k in range(nk):
                        F, D = self._i_face(i, j, k, True)
                        fi = F - D
                        F, D = self._j_face(i, j + 1, k, True)
                        fj = F - D
                        r = fi - self.hI[t, j, k] + fj - self.hJ[t, k] + self.Fk[i, j, k + 1] - self.Fk[i, j, k]
                        if phi != 0.0 or inv_dt != 0.0:
                            r += inv_dt * (phi * self.vol[i, j, k] * self.U[i, j, k] - self.Sn[i, j, k])
                        if forced:
                            r += self.P[i, j, k]
                        self.R[i, j, k] = r
                        self.hI[t, j, k] = fi
                        self.hJ[t, k] = fj

    @ti.func
    def _first_plane(self, t):
        """First ``i`` plane of task ``t``'s contiguous run (it ends at ``_first_plane(t + 1)``)."""
        return t * self.ni // self.n_tasks

    @ti.kernel
    def face_fluxes(self):
        """Flux minus dissipation of every face of the state ``U`` into ``Fi, Fj, Fk`` (by the stage's
        separate face loops; the residual sums the same faces without storing them)."""
        self._primitive_loop(0, 0.0, False)
        self._sensors(True)
        self._i_faces(True, False)
        self._j_faces(True, False)
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for c in range(self.ni * self.nj):
            i = c // self.nj
            self._k_column(i, c - i * self.nj, True, False)

    # --- pseudo-time stage ------------------------------------------------------------------
    @ti.kernel
    def stage(self, alpha: ti.f64, beta: ti.f64, phi: ti.f64, inv_dt: ti.f64, last: ti.i32, cfl: ti.f64,
              smooth: ti.i32, forced: ti.i32) -> ti.f64:
        """One Runge-Kutta stage (module notes); returns ``sum (R*_rho / V)^2`` of the stage's input.

        Expects ``W`` current for ``U``, ``U0`` and ``dtau`` of the iteration; leaves ``U``, ``W`` and, at the
        ``last`` stage, ``U0 = U`` and the new ``dtau``.  With ``smooth``, the update
        ``dtau R* / V`` is smoothed along ``i``, ``j`` and ``k`` before it is applied (``R`` holds it); with
        ``forced``, ``R*`` has the multigrid forcing ``P`` added."""
        diss = beta > 0.0
        self._sensors(diss)
        self._i_faces(diss, True)
        self._j_faces(diss, True)
        total = 0.0
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for c in range(self.ni * self.nj):  # the k faces of a column, then its cells' update
            i = c // self.nj
            j = c - i * self.nj
            self._k_column(i, j, diss, True)
            for k in range(self.nk):
                conv = self._face_sum(self.Fi, self.Fj, self.Fk, i, j, k)
                D = self.Dc[i, j, k]
                if diss:
                    D = self._face_sum(self.Di, self.Dj, self.Dk, i, j, k)
                    if beta < 1.0:
                        D = beta * D + (1.0 - beta) * self.Dc[i, j, k]
                    self.Dc[i, j, k] = D
                V = self.vol[i, j, k]
                r = conv - D + inv_dt * (phi * V * self.U0[i, j, k] - self.Sn[i, j, k])
                if forced:
                    r += self.P[i, j, k]
                total += (r[0] / V) ** 2
                dt = self.dtau[i, j, k]
                if smooth:
                    self.R[i, j, k] = (dt / V) * r
                else:
                    a = alpha / (1.0 + alpha * phi * dt * inv_dt)
                    Uc = self.U0[i, j, k] - (a * dt / V) * r
                    self.U[i, j, k] = Uc
                    if last:
                        self.U0[i, j, k] = Uc
        ti.loop_config(serialize=ti.static(self.serial))
        for j in range(self.nj):  # the i lines of plane j (cut at the seam), k innermost
            if smooth:
                self._smooth_i(j)
        ti.loop_config(serialize=ti.static(self.serial))
        for i in range(self.ni):  # plane i: its j lines, its k lines, the update
            if smooth:
                self._smooth_jk(i)
                for j, k in ti.ndrange(self.nj, self.nk):
                    a = alpha / (1.0 + alpha * phi * self.dtau[i, j, k] * inv_dt)
                    Uc = self.U0[i, j, k] - a * self.R[i, j, k]
                    self.U[i, j, k] = Uc
                    if last:
                        self.U0[i, j, k] = Uc
        self._primitive_loop(last, cfl, True)
        return total

    @ti.func
    def _smooth_i(self, j):
        """``(1 - eps_i delta_i^2) x = R`` on the lines ``(j, k)`` over ``i``, in place (Thomas)."""
        e = self.par[2]
        if e > 0.0:
            for k in range(self.nk):
                self.R[0, j, k] = self.R[0, j, k] * self.invi[0]
            for i in range(1, self.ni):
                for k in range(self.nk):
                    self.R[i, j, k] = (self.R[i, j, k] + e * self.R[i - 1, j, k]) * self.invi[i]
            for ii in range(self.ni - 1):
                i = self.ni - 2 - ii
                for k in range(self.nk):
                    self.R[i, j, k] = self.R[i, j, k] - self.cpi[i] * self.R[i + 1, j, k]

    @ti.func
    def _smooth_jk(self, i):
        """The same along ``j`` (lines ``(i, k)``) and then along ``k`` (lines ``(i, j)``) of plane ``i``."""
        e = self.par[3]
        if e > 0.0:
            for k in range(self.nk):
                self.R[i, 0, k] = self.R[i, 0, k] * self.invj[0]
            for j in range(1, self.nj):
                for k in range(self.nk):
                    self.R[i, j, k] = (self.R[i, j, k] + e * self.R[i, j - 1, k]) * self.invj[j]
            for jj in range(self.nj - 1):
                j = self.nj - 2 - jj
                for k in range(self.nk):
                    self.R[i, j, k] = self.R[i, j, k] - self.cpj[j] * self.R[i, j + 1, k]
        e = self.par[4]
        if e > 0.0:
            for j in range(self.nj):
                prev = self.R[i, j, 0] * self.invk[0]
                self.R[i, j, 0] = prev
                for k in range(1, self.nk):
                    prev = (self.R[i, j, k] + e * prev) * self.invk[k]
                    self.R[i, j, k] = prev
                nxt = self.R[i, j, self.nk - 1]
                for kk in range(self.nk - 1):
                    k = self.nk - 2 - kk
                    y = self.R[i, j, k] - self.cpk[k] * nxt
                    self.R[i, j, k] = y
                    nxt = y

    # --- sequences of kernels ---------------------------------------------------------------
    def begin_pseudo(self, cfl: float) -> None:
        """Primitives, pseudo-time step and ``U0 = U`` before the first pseudo-iteration."""
        self.primitives(1, cfl)

    def pseudo_iteration(self, cfl: float, phi: float = 0.0, inv_dt: float = 0.0, forced: bool = False) -> float:
        """One five-stage pseudo-time iteration (``forced``: of ``R* + P = 0``, a multigrid coarse level's
        problem); returns the RMS of ``R*_rho / V`` (``+ P``) at its first stage."""
        norm = 0.0
        smooth = int(max(self.eps) > 0.0)
        for s in range(5):
            ssq = self.stage(RK5_ALPHA[s], RK5_BETA[s], phi, inv_dt, int(s == 4), cfl, smooth, int(forced))
            if s == 0:
                norm = float(np.sqrt(ssq / self.n_cells))
        return norm

    def take_bad(self) -> bool:
        """Whether a negative density or pressure (or NaN) was seen since the last call."""
        b = bool(self.bad[None])
        self.bad[None] = 0
        return b
