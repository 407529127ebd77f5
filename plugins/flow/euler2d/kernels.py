"""The cell-centred JST discretisation on a rigidly moving O-grid, as Taichi kernels.

Residual
--------
For cell :math:`(i, j)` of area :math:`A_{ij}` (Jameson, Schmidt & Turkel, AIAA 81-1259, 1981,
eqns 9-13; Blazek 2005, sec. 4.3.1):

.. math::
    A_{ij} \\frac{dU_{ij}}{dt} + R_{ij} = 0, \\qquad
    R_{ij} = \\hat H_{i+1/2} - \\hat H_{i-1/2} + \\hat H_{j+1/2} - \\hat H_{j-1/2},

    \\hat H_{i+1/2} = \\tfrac12 \\left[H(U_i) + H(U_{i+1})\\right]_{S_{i+1/2}, V_{g,i+1/2}} - d_{i+1/2},

    d_{i+1/2} = \\lambda_{i+1/2} \\left[\\varepsilon^{(2)}_{i+1/2} (U_{i+1} - U_i)
        - \\varepsilon^{(4)}_{i+1/2} (U_{i+2} - 3 U_{i+1} + 3 U_i - U_{i-1})\\right],

    \\varepsilon^{(2)}_{i+1/2} = \\kappa^{(2)} \\max(\\nu_i, \\nu_{i+1}), \\quad
    \\varepsilon^{(4)}_{i+1/2} = \\max(0, \\kappa^{(4)} - \\varepsilon^{(2)}_{i+1/2}), \\quad
    \\nu_i = \\frac{|p_{i+1} - 2 p_i + p_{i-1}|}{p_{i+1} + 2 p_i + p_{i-1}},

    \\lambda_{i+1/2} = |\\bar{\\mathbf{u}} \\cdot \\mathbf{S} - V_g| + \\bar a |\\mathbf{S}|

with bars the mean of the two cells.  At the wall (``j = -1/2``) the flux is the pressure of the wall
cell, :math:`(0, p S_x, p S_y, p V_g)`, the slip condition on a moving wall, and no dissipation; at
the far field the flux is :math:`H` of the characteristic boundary state
(:func:`~benchsuite_plugins.flow.euler2d.physics.farfield_state`), no dissipation.  Stencils that reach
past a boundary use the linear extrapolation :math:`U_{-1} = 2 U_0 - U_1` (so the fourth difference
is one-sided there) and :math:`p_{-1} = p_0` in the sensor; likewise at the far-field side.

Moving mesh
-----------
The grid moves rigidly: rotation :math:`\\theta(t)` about the elastic axis and translation.  Face
normals are :math:`\\mathbf{S} = \\mathsf{R}(\\theta) \\mathbf{S}_{body}`, face velocities are the exact
rigid-body velocities at face midpoints,
:math:`\\mathbf{v}_g = \\dot\\theta \\, \\hat z \\times \\mathbf{r} + \\dot{\\mathbf{x}}_{ea}`.  Cell areas stay
constant, and because :math:`\\mathbf{v}_g` is linear in position the midpoint rule integrates
:math:`\\oint \\mathbf{v}_g \\cdot d\\mathbf{S} = A \\nabla \\cdot \\mathbf{v}_g = 0` exactly: the geometric
conservation law holds to round-off (Thomas & Lombard, AIAA J. 17(10) 1979).

Pseudo time
-----------
Dual time stepping (Jameson, AIAA 91-1596, 1991) with BDF2 in physical time:

.. math::
    R^*(U) = R(U) + \\frac{A}{\\Delta t} \\left(\\tfrac32 U - 2 U^n + \\tfrac12 U^{n-1}\\right) + P
           \\equiv R(U) + \\frac{A}{\\Delta t} (\\phi U - S^n) + P

(BDF1 for the first step: :math:`\\phi = 1, S^n = U^n`; BDF3: :math:`\\phi = 11/6`,
:math:`S^n = 3 U^n - \\tfrac32 U^{n-1} + \\tfrac13 U^{n-2}`, started by a trapezoidal step,
:math:`\\phi = 2`, :math:`S^n = 2 U^n - \\Delta t R(U^n) / A`, and a BDF2 step, see the solver;
steady: :math:`\\phi = 0`; :math:`P` is the
multigrid forcing, zero on the finest grid), marched to :math:`R^* = 0` in pseudo time by the
five-stage hybrid scheme (Martinelli & Jameson, AIAA 88-0414; Blazek sec. 6.1.1) with the
physical-time term point-implicit (Melson, Sanetrik & Atkins, NASA TM-107746, 1993),

.. math::
    U^{(k)} = U^{(0)} - \\frac{\\alpha_k \\, \\overline{\\Delta\\tau R^*_k / A}}{1 + \\alpha_k \\phi \\Delta\\tau / \\Delta t},
    \\quad \\alpha = (\\tfrac14, \\tfrac16, \\tfrac38, \\tfrac12, 1),

dissipation re-evaluated at stages 1, 3, 5 and blended with weights :math:`\\beta = (1, 0, 0.56, 0, 0.44)`
(the blend is linear, so it is kept per cell, :math:`D_k = \\beta_k \\sum d(U^{(k-1)}) + (1 - \\beta_k) D_{k-1}`),
local pseudo-time steps :math:`\\Delta\\tau = \\mathrm{CFL} \\, A / (\\Lambda_\\xi + \\Lambda_\\eta)`, and
implicit residual smoothing (Jameson & Baker, AIAA 83-1929) with constant coefficients,
:math:`(1 - \\epsilon \\delta_\\xi^2)(1 - \\epsilon \\delta_\\eta^2) \\bar r = r`, solved line by line as
tridiagonal systems in both directions (in :math:`\\xi` the line is cut at the wake cut, where the
ends take ``1 + eps``, as at the wall and the far field: the smoothing only accelerates the
pseudo-time iterations, it does not change what they converge to, and the cut saves the
Sherman-Morrison pass of the cyclic system).  The pseudo-time
iterations are accelerated by the full-approximation-storage multigrid of
:mod:`~benchsuite_plugins.flow.euler2d.multigrid`, whose coarse grids are instances of the same
class with the forcing :math:`P` switched on.

Layout
------
Cells ``(i, j)``; ``i`` periodic around the section, ``j = 0`` at the wall.  Faces ``Si[i, j]`` between
cells ``i`` and ``i + 1``; ``Sj[i, k]`` between cells ``k - 1`` and ``k`` (``k = 0`` wall, ``k = nj`` far
field).  Fields are row-major with ``j`` fastest, so ``jb`` neighbouring lines at one ``i`` are
contiguous.

Performance
-----------
Taichi parallelises only the outermost loops of a kernel, one parallel task per top-level loop.  Four
facts of Taichi 1.7.4 on this project's 2-vCPU guests shape the kernels; each was measured here (the
first three on a KVM guest, the last on an AMD EPYC one):

* Taichi's default CPU pass ``make_cpu_multithreaded_range_for`` cuts every range-for into one
  static chunk per thread of at least 512 iterations and ignores ``block_dim``, so a loop of under
  1024 iterations, such as a sweep over 10-40 blocks of lines, runs on one thread whatever
  ``cpu_max_num_threads`` says (a 16-task test loop: 1.0x on two threads).
  :func:`~benchsuite_plugins.flow.euler2d.ensure_taichi` switches the pass off
  (``make_cpu_multithreading_loop=False``; the same loop: 1.9x), and because Taichi's offline-cache
  key leaves that option out, keeps its kernel cache in a directory of its own.
* On the guest these kernels were tuned on, waking the thread pool cost 100-200 us per parallel
  loop (a loop over 1000 cells: 95 us against 15 us for a serial kernel): a thread woken on the
  other vCPU waited for an inter-processor interrupt to a halted virtual CPU (a pthread
  condition-variable ping-pong between the two vCPUs: 60 us a round trip, 6 us on one vCPU).  On
  a later guest it is 40-80 us (``tests/benchmarks/wake.py``: a loop of next to no work, 83-123 us
  a call through the pool of one thread or two, 40-70 us serialised), so the cost depends on the
  host and is measured, not assumed.  Grids under ``SERIAL_CELLS`` cells (the coarse
  mesh, 12 800 cells, and every multigrid coarse level) therefore run all loops on the calling
  thread (``serialize``), as does every grid when Taichi has one thread; on the coarse mesh a stage
  takes 0.6-1.0 ms serial against 1.0-1.1 ms on two threads.
* Tasks on two threads that write neighbouring memory share cache lines (test kernel on 640 x 320:
  0.90 ms with the threads' blocks of lines adjacent, 0.59 ms far apart, 0.78 ms serial), so each
  task takes one contiguous run of columns (in the smoothing pass, of blocks of lines; ``n_tasks``
  tasks), and flat loops ``TASKS_PER_THREAD`` contiguous chunks each.
* State carried from one iteration of an inner loop to the next is what the code generator handles
  worst.  The kernels used to sweep blocks of ``jb`` lines along ``i``, carrying each line's last
  ``i``-face flux and the block's last ``j``-face flux from cell to cell in local arrays.  The
  column passes below compute the same sums (to 3e-14 of the largest residual) with inner loops over
  ``j`` that read and write only per-column buffers, and are faster: on the coarse mesh, residual
  0.71-1.16 -> 0.42-0.60 ms and a five-stage pseudo-iteration 5.4-7.0 -> 3.2-4.3 ms; on the medium
  mesh on one thread 4.85 -> 2.33 ms and 43.5 -> 16.5 ms (old and new in alternating processes, three
  rounds and one, at 9fb7e81, on a 2-vCPU AMD EPYC guest).  LLVM vectorises the flat loop of the
  primitive variables four cells wide (``<4 x double>`` divides and square roots), not the column
  passes.

The kernels:

* :meth:`EulerKernels.residual_fused` is the stand-alone residual.  Loop 1 computes the primitive
  variables over all cells, as one flat range.  Loop 2 runs the column passes: each task takes a
  contiguous run of columns ``i``, and for each column
  (a) puts the ``j`` pressure sensors of its cells into ``cnj``;
  (b) puts the flux minus dissipation of its ``j`` faces into ``cF`` (:meth:`_column_faces`: the
  faces whose stencil lies inside the grid in one loop; the two with an extrapolated state, the
  wall and the far field apart);
  (c) loops over its cells: computes each cell's ``i + 1/2`` face, takes the ``i - 1/2`` face from
  the carried buffer ``hF`` (and its ``i`` sensor from ``cni``), sums the residual and carries the
  new face on.
  Every face flux is computed once; a task's first column also computes its left face
  (:meth:`_carry_start`).
* :meth:`EulerKernels.stage` is one whole Runge-Kutta stage in one launch of three parallel loops:
  * loop 1, the column passes with flux and dissipation kept apart (``cF, cD``, ``hF, hD``), so that
    the dissipation is blended and stored; the physical-time term and the forcing; the scaling by
    ``dtau / A``;
  * loop 1b, over blocks of ``jb`` lines (:func:`block_lines`; at each ``i`` a block's lines are
    contiguous), the ``i`` smoothing: forward elimination and back substitution;
  * loop 2, over columns ``i``: the ``j`` smoothing, the update, the primitive variables and (last
    stage) the pseudo-time step.
  Nothing of a stage is stored per face.
* :meth:`EulerKernels.iteration_serial` runs all five stages of an iteration in one launch (serial
  grids).

What did not help, measured on the block sweeps the column passes replaced (the arithmetic per face is
unchanged):
* Unrolling a block's eight lines made the stage kernel take 30 s to compile and the residual
  0.87x as fast; a structure-of-arrays layout of the state (each component's eight lines contiguous,
  what an 8-wide SIMD load needs) 0.71x, both 0.70x (coarse mesh, A/B in one process, 40 alternated
  repeats of 5 calls, at afe8d38).
* Fewer floating-point operations did not help either.  The dissipation written
  :math:`\\lambda (\\varepsilon^{(2)} + 3 \\varepsilon^{(4)}) \\delta U - \\lambda \\varepsilon^{(4)} (U_{++} - U_-)`
  is 16 flops a face fewer; it measured 0.99-1.00x on the residual and 1.01-1.05x on a
  pseudo-iteration (A/B in one process, 30 alternated rounds, at 2ffa1f3).  With the mean flux also
  rewritten (3 flops fewer) the residual took 0.90-0.95x, so neither was kept.  Taichi 1.7.4's
  optimised LLVM IR (``ti.init(print_kernel_llvm_ir_optimized=True)``) shows why the count
  misleads: LLVM's SLP vectoriser already does the four components of a state together (84 ``fmul``
  and 41 ``fadd`` on ``<4 x double>``, 36 and 25 on ``<2 x double>``, 18 ``fdiv``), so a flop saved
  on each component is a quarter of an instruction, and the scalar per-face work (sensors, spectral
  radius, geometry) is untouched.

Cost of the stand-alone residual per cell (counted from the code, float64).  Flops: the primitive
variables about 10 (and a divide and a square root); each face two ALE fluxes and their average
(36), the spectral radius (12) and the JST dissipation (40), so about 90 flops a face; each cell's
two pressure sensors (7 flops and a divide each: the ``j`` one computed once per column into
``cnj``, the ``i`` one once and carried to the next column in ``cni``); per cell one ``i`` face and
``1 + 1/nj`` ``j`` faces, and the sums (12): **about 215 flops, 3 divides and a square root per
cell**.  Bytes that must come from beyond L1: ``U`` (32 B) read and ``W`` (32 B) written by loop 1,
then ``U`` and ``W`` (64 B), the face geometry ``Si, Vi, Li, Sj, Vj, Lj`` (64 B) read and ``R``
(32 B) written by loop 2; the neighbouring columns' ``U, W`` are reused from L1 (a column is
``nj x 64`` B, 5 KB on the coarse mesh) and the column buffers stay there: **about 220 B per
cell**, an intensity of about 1 flop/B.  At the 20-24 M cells/s of the benchmarks at this change
(coarse mesh on one thread, medium and fine on two; the guest above) that is 4-5 Gflop/s and
4.4-5.3 GB/s, below the 16 GB/s numpy's two-pass ``a + 1.5 b`` streams on one core of the same
guest (6.5 MB arrays, in L3): the kernel is bound by its instruction stream (divides, the scalar
sensors and spectral radii, address arithmetic), not by memory.  The stage kernel adds ``U0``,
``Sn``, the stored dissipation and ``dtau`` and the two smoothing passes (about 200 B and 60 flops
more per cell).
"""

import numpy as np
import taichi as ti

from benchsuite_plugins.flow.euler2d import ensure_taichi, taichi_threads
from benchsuite_plugins.flow.fv.jst import (  # noqa: F401
    RK5_ALPHA,
    RK5_BETA,
    SERIAL_CELLS,
    TASKS_PER_THREAD,
    line_smoothing_factors,
    task_size,
)
from benchsuite_plugins.flow.euler2d.physics import (
    GAMMA,
    ale_flux,
    farfield_state,
    pressure_sensor,
    primitive,
    vec2,
    vec4,
)

__all__ = ["EulerKernels", "RK5_ALPHA", "RK5_BETA", "block_lines", "line_smoothing_factors"]

# RK5_ALPHA, RK5_BETA, SERIAL_CELLS, TASKS_PER_THREAD and task_size: plugins/flow/fv/jst.py (both solvers')


def block_lines(nj: int, min_blocks: int = 8) -> int:
    """Lines per block of the ``i`` smoothing pass: the largest of 8, 4, 2, 1 dividing ``nj`` that
    leaves at least ``min_blocks`` blocks (parallel tasks), else 1."""
    for jb in (8, 4, 2):
        if nj % jb == 0 and nj // jb >= min_blocks:
            return jb
    return 1


@ti.data_oriented
class EulerKernels:
    """Fields and kernels of the discretisation on one mesh (module notes).

    Parameters
    ----------
    mesh : Mesh
        The O-grid (body frame).
    transparent_wall : bool
        Replace the slip wall by a characteristic far-field boundary (only for the free-stream
        preservation test, where a uniform flow must be an exact solution).
    area : ndarray, optional
        Cell areas to use instead of the mesh's own (a multigrid coarse level takes the sums of its
        fine cells, so that restriction conserves).
    """

    def __init__(self, mesh, transparent_wall: bool = False, area: np.ndarray | None = None,
                 serial: bool | None = None) -> None:
        ensure_taichi()
        ni, nj = mesh.ni, mesh.nj
        self.ni, self.nj = ni, nj
        # small grids (multigrid coarse levels) run their loops on the calling thread: waking the
        # thread pool costs more than their work; with one thread every grid runs on the calling thread (a pool of
        # one only adds the wake-ups)
        if serial is None:
            serial = ni * nj < SERIAL_CELLS or (taichi_threads() or 1) == 1
        self.serial = bool(serial)
        self.jb = block_lines(nj)
        self.n_blocks = nj // self.jb
        # iterations per parallel task (``block_dim``) of each loop: TASKS_PER_THREAD tasks per thread
        tasks = TASKS_PER_THREAD * (taichi_threads() or 1)
        self.bd_cells = task_size(ni * nj, tasks)
        self.bd_jfaces = task_size(ni * (nj + 1), tasks)
        # the column passes and the smoothing pass: one task per thread, each a contiguous run of
        # columns (of blocks of lines), so that the threads write parts of R far apart
        self.n_tasks = 1 if self.serial else min(taichi_threads() or 1, self.n_blocks)
        self.bd_cols = task_size(ni, tasks)
        self.transparent_wall = int(bool(transparent_wall))
        g = mesh.geometry()
        f64 = ti.f64
        V2 = lambda shape: ti.Vector.field(2, f64, shape=shape)  # noqa: E731
        V4 = lambda shape: ti.Vector.field(4, f64, shape=shape)  # noqa: E731
        S = lambda shape: ti.field(f64, shape=shape)  # noqa: E731
        # body-frame geometry
        self.area = S((ni, nj))
        self.Si_b, self.Xi_b, self.Li = V2((ni, nj)), V2((ni, nj)), S((ni, nj))
        self.Sj_b, self.Xj_b, self.Lj = V2((ni, nj + 1)), V2((ni, nj + 1)), S((ni, nj + 1))
        self.Lci, self.Lcj = S((ni, nj)), S((ni, nj))
        # current (inertial) geometry: normals and swept normal velocities
        self.Si, self.Vi = V2((ni, nj)), S((ni, nj))
        self.Sj, self.Vj = V2((ni, nj + 1)), S((ni, nj + 1))
        # state
        self.U, self.U0, self.Sn, self.W = V4((ni, nj)), V4((ni, nj)), V4((ni, nj)), V4((ni, nj))
        self.Un, self.Unm1, self.Unm2, self.Unm3 = V4((ni, nj)), V4((ni, nj)), V4((ni, nj)), V4((ni, nj))
        self.Ustart = V4((ni, nj))  # a physical step's initial guess (to restart the step from)
        self.R = V4((ni, nj))  # residual, or the smoothed update of a stage
        self.Dc = V4((ni, nj))  # blended dissipation, summed over the cell's faces
        self.P = V4((ni, nj))  # multigrid forcing (coarse levels)
        self.Ur = V4((ni, nj))  # the restricted state a coarse level started from (its correction's origin)
        # column passes: each task's buffers of the column in hand (its j faces and sensors) and of
        # the i faces carried from the previous column
        T = self.n_tasks
        self.cF, self.cD, self.cnj = V4((T, nj + 1)), V4((T, nj + 1)), S((T, nj))
        self.hF, self.hD, self.cni = V4((T, nj)), V4((T, nj)), S((T, nj))
        self.dtau = S((ni, nj))
        self.Winf = ti.Vector.field(4, f64, shape=())
        self.par = S((5,))  # k2, k4, eps_i, eps_j, e2_min
        self.rk = ti.field(f64, shape=(5, 2))  # alpha_k, beta_k
        self.bad = ti.field(ti.i32, shape=())
        self.forces = S((3,))
        # residual smoothing factors
        self.cpi, self.invi = S((ni,)), S((ni,))
        self.cpj, self.invj = S((nj,)), S((nj,))
        self.eps = (0.0, 0.0)

        self.area.from_numpy(np.asarray(g["area"] if area is None else area, dtype=float))
        self.Si_b.from_numpy(g["Si"])
        self.Xi_b.from_numpy(g["Xi"])
        self.Li.from_numpy(np.linalg.norm(g["Si"], axis=-1))
        self.Sj_b.from_numpy(g["Sj"])
        self.Xj_b.from_numpy(g["Xj"])
        self.Lj.from_numpy(np.linalg.norm(g["Sj"], axis=-1))
        Sci = 0.5 * (g["Si"] + np.roll(g["Si"], 1, axis=0))
        Scj = 0.5 * (g["Sj"][:, 1:] + g["Sj"][:, :-1])
        self.Lci.from_numpy(np.linalg.norm(Sci, axis=-1))
        self.Lcj.from_numpy(np.linalg.norm(Scj, axis=-1))
        self.rk.from_numpy(np.array([RK5_ALPHA, RK5_BETA]).T.copy())
        self.set_dissipation(0.5, 1.0 / 32.0)
        self.set_smoothing(0.0, 0.0)
        self.set_motion(0.0, 0.0, (0.0, 0.0), 0.25)

    # --- parameters ------------------------------------------------------------------------
    def set_dissipation(self, k2: float, k4: float, e2_min: float = 0.0) -> None:
        """JST coefficients; ``e2_min`` is a floor on :math:`\\varepsilon^{(2)}` (a first-order
        dissipation everywhere, for the multigrid coarse levels; 0 on the grid that is solved)."""
        self.par[0] = float(k2)
        self.par[1] = float(k4)
        self.par[4] = float(e2_min)

    def set_smoothing(self, eps_i: float, eps_j: float) -> None:
        """Implicit residual smoothing coefficients in ``i`` and ``j`` (0 switches it off)."""
        self.eps = (float(eps_i), float(eps_j))
        self.par[2] = max(float(eps_i), 0.0)
        self.par[3] = max(float(eps_j), 0.0)
        cp, inv = line_smoothing_factors(self.ni, max(eps_i, 0.0))
        self.cpi.from_numpy(cp)
        self.invi.from_numpy(inv)
        cp, inv = line_smoothing_factors(self.nj, max(eps_j, 0.0))
        self.cpj.from_numpy(cp)
        self.invj.from_numpy(inv)

    def set_freestream(self, mach: float, alpha: float) -> np.ndarray:
        """Free stream ``(rho, u, v, p) = (1, cos a, sin a, 1/(gamma M^2))``; returns it."""
        w = np.array([1.0, np.cos(alpha), np.sin(alpha), 1.0 / (GAMMA * mach**2)])
        self.Winf[None] = w
        return w

    def set_motion(self, theta: float, theta_dot: float, velocity=(0.0, 0.0), x_ea: float = 0.25) -> None:
        """Place the grid: rotation ``theta`` (counter-clockwise, rate ``theta_dot``) about the elastic
        axis ``(x_ea, 0)`` of the body frame, whose velocity is ``velocity``.

        Only normals and swept velocities enter the fluxes: areas are invariant under rigid motion,
        and a translation changes neither normals nor moments about the moving elastic axis.
        """
        vx, vy = float(velocity[0]), float(velocity[1])
        self._set_motion(float(np.cos(theta)), float(np.sin(theta)), float(theta_dot), vx, vy, float(x_ea))
        self.motion = dict(theta=float(theta), theta_dot=float(theta_dot), vx=vx, vy=vy, x_ea=float(x_ea))

    @ti.kernel
    def _set_motion(self, c: ti.f64, s: ti.f64, om: ti.f64, vx: ti.f64, vy: ti.f64, xea: ti.f64):
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cells))
        for q in range(self.ni * self.nj):
            i = q // self.nj
            j = q - i * self.nj
            Sb = self.Si_b[i, j]
            S = vec2(c * Sb[0] - s * Sb[1], s * Sb[0] + c * Sb[1])
            rb = self.Xi_b[i, j] - vec2(xea, 0.0)
            r = vec2(c * rb[0] - s * rb[1], s * rb[0] + c * rb[1])
            self.Si[i, j] = S
            self.Vi[i, j] = (vx - om * r[1]) * S[0] + (vy + om * r[0]) * S[1]
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_jfaces))
        for q in range(self.ni * (self.nj + 1)):
            i = q // (self.nj + 1)
            k = q - i * (self.nj + 1)
            Sb = self.Sj_b[i, k]
            S = vec2(c * Sb[0] - s * Sb[1], s * Sb[0] + c * Sb[1])
            rb = self.Xj_b[i, k] - vec2(xea, 0.0)
            r = vec2(c * rb[0] - s * rb[1], s * rb[0] + c * rb[1])
            self.Sj[i, k] = S
            self.Vj[i, k] = (vx - om * r[1]) * S[0] + (vy + om * r[0]) * S[1]

    # --- state helpers ---------------------------------------------------------------------
    @ti.kernel
    def fill(self, rho: ti.f64, u: ti.f64, v: ti.f64, p: ti.f64):
        for i, j in self.U:
            self.U[i, j] = vec4(rho, rho * u, rho * v, p / (GAMMA - 1.0) + 0.5 * rho * (u * u + v * v))

    @ti.kernel
    def copy(self, dst: ti.template(), src: ti.template()):
        for I in ti.grouped(dst):
            dst[I] = src[I]

    @ti.kernel
    def new_step(self, c1: ti.f64, c2: ti.f64, c3: ti.f64, order: ti.i32):
        """Start of a physical step: the time levels shift (``U^n = U``, ``U^{n-1} = U^n``, ...), the
        BDF source is :math:`S^n = c_1 U^n + c_2 U^{n-1} + c_3 U^{n-2}` (BDF3: 3, -3/2, 1/3; BDF2:
        2, -1/2, 0; BDF1: 1, 0, 0), and the initial guess the polynomial extrapolation of the given
        ``order`` through the last levels,

        .. math::
            U^{(0)} = 2 U^n - U^{n-1}, \\quad 3 U^n - 3 U^{n-1} + U^{n-2}, \\quad
            4 U^n - 6 U^{n-1} + 4 U^{n-2} - U^{n-3}

        (orders 1, 2, 3; order 0 keeps :math:`U^{(0)} = U^n`)."""
        for i, j in self.U:
            U0 = self.U[i, j]
            U1 = self.Un[i, j]
            U2 = self.Unm1[i, j]
            U3 = self.Unm2[i, j]
            self.Unm3[i, j] = U3
            self.Unm2[i, j] = U2
            self.Unm1[i, j] = U1
            self.Un[i, j] = U0
            self.Sn[i, j] = c1 * U0 + c2 * U1 + c3 * U2
            if order == 1:
                self.U[i, j] = 2.0 * U0 - U1
            elif order == 2:
                self.U[i, j] = 3.0 * U0 - 3.0 * U1 + U2
            elif order == 3:
                self.U[i, j] = 4.0 * U0 - 6.0 * U1 + 4.0 * U2 - U3

    @ti.kernel
    def add_residual_to_source(self, scale: ti.f64):
        """:math:`S^n \\mathrel{+}= (\\text{scale} / A) R`: with :math:`S^n = 2 U^n` and ``scale = -dt``,
        the source of a trapezoidal step (``R`` the residual of :math:`U^n` at its own grid position)."""
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cells))
        for c in range(self.ni * self.nj):
            i = c // self.nj
            j = c - i * self.nj
            self.Sn[i, j] += (scale / self.area[i, j]) * self.R[i, j]

    # --- primitive variables and the pseudo-time step ------------------------------------------
    @ti.kernel
    def primitives(self, compute_dt: ti.i32, cfl: ti.f64):
        """``W = (u, v, p, a)`` per cell; with ``compute_dt`` also ``U0 = U`` and the local pseudo-time step."""
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cells))
        for c in range(self.ni * self.nj):
            i = c // self.nj
            j = c - i * self.nj
            self._primitive_cell(i, j, compute_dt, cfl)
            if compute_dt:
                self.U0[i, j] = self.U[i, j]

    @ti.func
    def _primitive_cell(self, i, j, compute_dt, cfl):
        Uc = self.U[i, j]
        W = primitive(Uc)
        self.W[i, j] = W
        if Uc[0] <= 0.0 or W[2] <= 0.0 or not (Uc[0] == Uc[0]):
            self.bad[None] = 1
        if compute_dt:
            im = ti.select(i > 0, i - 1, self.ni - 1)
            Sx = 0.5 * (self.Si[i, j] + self.Si[im, j])
            Vx = 0.5 * (self.Vi[i, j] + self.Vi[im, j])
            Se = 0.5 * (self.Sj[i, j] + self.Sj[i, j + 1])
            Ve = 0.5 * (self.Vj[i, j] + self.Vj[i, j + 1])
            lam = (ti.abs(W[0] * Sx[0] + W[1] * Sx[1] - Vx) + W[3] * self.Lci[i, j]
                   + ti.abs(W[0] * Se[0] + W[1] * Se[1] - Ve) + W[3] * self.Lcj[i, j])
            self.dtau[i, j] = cfl * self.area[i, j] / lam

    # --- face fluxes --------------------------------------------------------------------------
    @ti.func
    def _i_flux(self, i, j):
        """Central convective flux through face ``i+1/2`` of line ``j``."""
        ip = ti.select(i < self.ni - 1, i + 1, 0)
        S = self.Si[i, j]
        Vg = self.Vi[i, j]
        return 0.5 * (ale_flux(self.U[i, j], self.W[i, j], S, Vg) + ale_flux(self.U[ip, j], self.W[ip, j], S, Vg))

    @ti.func
    def _nu_i(self, i, j):
        """Pressure sensor of cell ``(i, j)`` along ``i`` (periodic)."""
        im = ti.select(i > 0, i - 1, self.ni - 1)
        ip = ti.select(i < self.ni - 1, i + 1, 0)
        return pressure_sensor(self.W[im, j][2], self.W[i, j][2], self.W[ip, j][2])

    @ti.func
    def _nu_j(self, i, j):
        """Pressure sensor of cell ``(i, j)`` along ``j`` (``p_{-1} = p_0`` and ``p_{nj} = p_{nj-1}``)."""
        jm = ti.max(j - 1, 0)
        jp = ti.min(j + 1, self.nj - 1)
        return pressure_sensor(self.W[i, jm][2], self.W[i, j][2], self.W[i, jp][2])

    @ti.func
    def _diss(self, Um, U0, U1, Upp, W0, W1, S, Vg, L, k2, k4, nu0, nu1):
        """JST dissipation ``d`` through a face between the states ``U0, U1`` (``Um, Upp`` the outer
        ones of the stencil), of normal ``S``, length ``L`` and swept velocity ``Vg``; ``nu0, nu1``
        the sensors of its two cells."""
        e2 = ti.max(k2 * ti.max(nu0, nu1), self.par[4])
        e4 = ti.max(0.0, k4 - e2)
        lam = ti.abs(0.5 * ((W0[0] + W1[0]) * S[0] + (W0[1] + W1[1]) * S[1]) - Vg) + 0.5 * (W0[3] + W1[3]) * L
        return lam * (e2 * (U1 - U0) - e4 * (Upp - 3.0 * U1 + 3.0 * U0 - Um))

    @ti.func
    def _i_diss(self, i, j, k2, k4, nu0, nu1):
        """JST dissipation through face ``i+1/2`` of line ``j`` (periodic stencil)."""
        ni = self.ni
        im = ti.select(i > 0, i - 1, ni - 1)
        ip = ti.select(i < ni - 1, i + 1, 0)
        ipp = ti.select(ip < ni - 1, ip + 1, 0)
        return self._diss(self.U[im, j], self.U[i, j], self.U[ip, j], self.U[ipp, j], self.W[i, j], self.W[ip, j],
                          self.Si[i, j], self.Vi[i, j], self.Li[i, j], k2, k4, nu0, nu1)

    @ti.func
    def _j_boundary_flux(self, i, k, Winf):
        """Convective flux through the wall face (``k = 0``) or the far-field face (``k = nj``) of column ``i``."""
        nj = self.nj
        S = self.Sj[i, k]
        Vg = self.Vj[i, k]
        H = vec4(0.0)
        if k == 0:
            U0 = self.U[i, 0]
            W0 = self.W[i, 0]
            if self.transparent_wall:
                Ub = farfield_state(U0, W0, -S, self.Lj[i, 0], -Vg, Winf)
                H = ale_flux(Ub, primitive(Ub), S, Vg)
            else:
                H = vec4(0.0, W0[2] * S[0], W0[2] * S[1], W0[2] * Vg)
        else:
            U0 = self.U[i, nj - 1]
            W0 = self.W[i, nj - 1]
            Ub = farfield_state(U0, W0, S, self.Lj[i, k], Vg, Winf)
            H = ale_flux(Ub, primitive(Ub), S, Vg)
        return H

    @ti.func
    def _store_face(self, Fb: ti.template(), Db: ti.template(), t, n, F, D, split: ti.template()):
        """A face's flux ``F`` and dissipation ``D`` into task ``t``'s buffers at ``n``: apart (``split``,
        the stage keeps the dissipation for its blending) or as their difference (the residual)."""
        if ti.static(split):
            Fb[t, n] = F
            Db[t, n] = D
        else:
            Fb[t, n] = F - D

    @ti.func
    def _j_face(self, t, i, f, Um, Upp, k2, k4, diss, split: ti.template()):
        """Interior face ``f`` of column ``i`` (cells ``f - 1`` and ``f``) into task ``t``'s column
        buffers: with ``split`` the convective flux into ``cF`` and (``diss``) the dissipation into
        ``cD``, else their difference into ``cF``; ``Um, Upp`` the stencil's outer states."""
        U0 = self.U[i, f - 1]
        W0 = self.W[i, f - 1]
        U1 = self.U[i, f]
        W1 = self.W[i, f]
        S = self.Sj[i, f]
        Vg = self.Vj[i, f]
        F = 0.5 * (ale_flux(U0, W0, S, Vg) + ale_flux(U1, W1, S, Vg))
        D = vec4(0.0)
        if diss:
            D = self._diss(Um, U0, U1, Upp, W0, W1, S, Vg, self.Lj[i, f], k2, k4, self.cnj[t, f - 1], self.cnj[t, f])
        self._store_face(self.cF, self.cD, t, f, F, D, split)

    @ti.func
    def _column_faces(self, t, i, Winf, k2, k4, diss, split: ti.template()):
        """The ``j`` faces of column ``i`` into task ``t``'s buffers (:meth:`_j_face`), each a loop over
        the column without loop-carried state: the ``j`` sensors, the faces with the whole stencil
        inside the grid, then the two with one extrapolated state (``U_{-1} = 2 U_0 - U_1`` and likewise
        at the far-field side), the wall and the far field (no dissipation)."""
        nj = self.nj
        if diss:
            for j in range(nj):
                self.cnj[t, j] = self._nu_j(i, j)
        for f in range(2, nj - 1):
            self._j_face(t, i, f, self.U[i, f - 2], self.U[i, f + 1], k2, k4, diss, split)
        U0 = self.U[i, 0]
        self._j_face(t, i, 1, 2.0 * U0 - self.U[i, 1], self.U[i, 2], k2, k4, diss, split)
        Ub = self.U[i, nj - 1]
        self._j_face(t, i, nj - 1, self.U[i, nj - 3], 2.0 * Ub - self.U[i, nj - 2], k2, k4, diss, split)
        self.cF[t, 0] = self._j_boundary_flux(i, 0, Winf)
        self.cF[t, nj] = self._j_boundary_flux(i, nj, Winf)
        if ti.static(split):
            self.cD[t, 0] = vec4(0.0)
            self.cD[t, nj] = vec4(0.0)

    @ti.func
    def _carry_start(self, t, i0, k2, k4, diss, split: ti.template()):
        """Face ``i0 - 1/2`` (periodic), the first left face of task ``t``'s columns, into its carried
        buffers: flux ``hF``, dissipation ``hD`` (with ``split``; else ``hF`` takes their difference)
        and the ``i`` sensor ``cni`` of the cells of column ``i0``."""
        im = ti.select(i0 > 0, i0 - 1, self.ni - 1)
        for j in range(self.nj):
            F = self._i_flux(im, j)
            D = vec4(0.0)
            if diss:
                n1 = self._nu_i(i0, j)
                D = self._i_diss(im, j, k2, k4, self._nu_i(im, j), n1)
                self.cni[t, j] = n1
            self._store_face(self.hF, self.hD, t, j, F, D, split)

    @ti.func
    def _first_column(self, t):
        """First column of task ``t``'s contiguous run (the run ends at ``_first_column(t + 1)``)."""
        return t * self.ni // self.n_tasks

    # --- residual --------------------------------------------------------------------------
    def residual(self) -> None:
        """The full residual ``R(U)`` into ``self.R`` (:meth:`residual_fused`, no time term)."""
        self.residual_fused(0.0, 0.0, 0)

    @ti.kernel
    def residual_fused(self, phi: ti.f64, inv_dt: ti.f64, forced: ti.i32):
        """``R*(U) = R(U) + A/dt (phi U - S^n) [+ P]`` in one kernel: the primitive variables, then the
        column passes, which compute every face flux once (module notes)."""
        self._residual_loops(phi, inv_dt, forced)

    @ti.func
    def _residual_loops(self, phi, inv_dt, forced):
        k2 = self.par[0]
        k4 = self.par[1]
        Winf = self.Winf[None]
        ni = self.ni
        nj = self.nj
        ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cells))
        for c in range(ni * nj):
            i = c // nj
            j = c - i * nj
            self.W[i, j] = primitive(self.U[i, j])
        ti.loop_config(serialize=ti.static(self.serial), block_dim=1)
        for t in range(self.n_tasks):  # one contiguous run of columns per task (module notes)
            c0 = self._first_column(t)
            self._carry_start(t, c0, k2, k4, True, False)
            for i in range(c0, self._first_column(t + 1)):
                ip = ti.select(i < ni - 1, i + 1, 0)
                self._column_faces(t, i, Winf, k2, k4, True, False)
                for j in range(nj):
                    n1 = self._nu_i(ip, j)
                    h = self._i_flux(i, j) - self._i_diss(i, j, k2, k4, self.cni[t, j], n1)
                    r = h - self.hF[t, j] + self.cF[t, j + 1] - self.cF[t, j]
                    if phi != 0.0 or inv_dt != 0.0:
                        r += (self.area[i, j] * inv_dt) * (phi * self.U[i, j] - self.Sn[i, j])
                    if forced:
                        r += self.P[i, j]
                    self.R[i, j] = r
                    self.hF[t, j] = h
                    self.cni[t, j] = n1

    # --- pseudo-time stage ------------------------------------------------------------------
    @ti.kernel
    def stage(self, alpha: ti.f64, beta: ti.f64, phi: ti.f64, inv_dt: ti.f64, forced: ti.i32,
              last: ti.i32, cfl: ti.f64, smooth_i: ti.i32, smooth_j: ti.i32) -> ti.f64:
        """One Runge-Kutta stage (module notes); returns ``sum (R*_rho / A)^2`` of the stage's input.

        Expects ``W`` current for ``U`` and ``U0``, ``dtau`` of the iteration; leaves ``U``, ``W``
        and, at the ``last`` stage, ``U0 = U`` and the new ``dtau``."""
        return self._stage_loops(alpha, beta, phi, inv_dt, forced, last, cfl, smooth_i, smooth_j, False)

    @ti.kernel
    def iteration_serial(self, phi: ti.f64, inv_dt: ti.f64, forced: ti.i32, cfl: ti.f64, smooth_i: ti.i32,
                         smooth_j: ti.i32) -> ti.f64:
        """The five stages of one iteration in one launch, on the calling thread (small grids)."""
        norm = 0.0
        ti.loop_config(serialize=True)
        for k in range(5):
            t = self._stage_loops(self.rk[k, 0], self.rk[k, 1], phi, inv_dt, forced, ti.select(k == 4, 1, 0),
                                  cfl, smooth_i, smooth_j, True)
            if k == 0:
                norm = t
        return norm

    @ti.func
    def _stage_loops(self, alpha, beta, phi, inv_dt, forced, last, cfl, smooth_i, smooth_j, nested: ti.template()):
        k2 = self.par[0]
        k4 = self.par[1]
        eps_i = self.par[2]
        eps_j = self.par[3]
        Winf = self.Winf[None]
        ni = self.ni
        nj = self.nj
        diss = beta > 0.0
        total = 0.0
        JB = ti.static(self.jb)
        # ---- loop 1: runs of columns: fluxes, blended dissipation, R*, dtau/A
        if ti.static(not nested):
            ti.loop_config(serialize=ti.static(self.serial), block_dim=1)
        for t in range(self.n_tasks):  # one contiguous run of columns per task (module notes)
            c0 = self._first_column(t)
            ssq = 0.0
            self._carry_start(t, c0, k2, k4, diss, True)
            for i in range(c0, self._first_column(t + 1)):
                ip = ti.select(i < ni - 1, i + 1, 0)
                self._column_faces(t, i, Winf, k2, k4, diss, True)
                for j in range(nj):
                    F = self._i_flux(i, j)
                    conv = F - self.hF[t, j] + self.cF[t, j + 1] - self.cF[t, j]
                    self.hF[t, j] = F
                    D = vec4(0.0)
                    if diss:
                        n1 = self._nu_i(ip, j)
                        hD = self._i_diss(i, j, k2, k4, self.cni[t, j], n1)
                        D = hD - self.hD[t, j] + self.cD[t, j + 1] - self.cD[t, j]
                        self.hD[t, j] = hD
                        self.cni[t, j] = n1
                        if beta < 1.0:
                            D = beta * D + (1.0 - beta) * self.Dc[i, j]
                        self.Dc[i, j] = D
                    else:
                        D = self.Dc[i, j]
                    A = self.area[i, j]
                    r = conv - D + (A * inv_dt) * (phi * self.U0[i, j] - self.Sn[i, j])
                    if forced:
                        r += self.P[i, j]
                    ssq += (r[0] / A) ** 2
                    self.R[i, j] = (self.dtau[i, j] / A) * r
            total += ssq
        # ---- loop 1b: blocks of JB lines: the i smoothing (line cut at the wake)
        if ti.static(not nested):
            ti.loop_config(serialize=ti.static(self.serial), block_dim=1)
        for t in range(self.n_tasks):
            if smooth_i:
                for jb in range(t * self.n_blocks // self.n_tasks, (t + 1) * self.n_blocks // self.n_tasks):
                    j0 = jb * JB
                    for jj in range(JB):
                        self.R[0, j0 + jj] = self.R[0, j0 + jj] * self.invi[0]
                    for i in range(1, ni):
                        for jj in range(JB):
                            j = j0 + jj
                            self.R[i, j] = (self.R[i, j] + eps_i * self.R[i - 1, j]) * self.invi[i]
                    for ii in range(ni - 1):
                        i = ni - 2 - ii
                        for jj in range(JB):
                            j = j0 + jj
                            self.R[i, j] = self.R[i, j] - self.cpi[i] * self.R[i + 1, j]
        # ---- loop 2: columns: j smoothing, update, primitives (and the pseudo-time step)
        if ti.static(not nested):
            ti.loop_config(serialize=ti.static(self.serial), block_dim=ti.static(self.bd_cols))
        for i in range(ni):
            if smooth_j:
                prev = vec4(0.0)
                for j in range(nj):
                    prev = (self.R[i, j] + eps_j * prev) * self.invj[j]
                    self.R[i, j] = prev
                nxt = self.R[i, nj - 1]
                for jj in range(nj - 1):
                    j = nj - 2 - jj
                    y = self.R[i, j] - self.cpj[j] * nxt
                    self.R[i, j] = y
                    nxt = y
            for j in range(nj):
                a = alpha / (1.0 + alpha * phi * self.dtau[i, j] * inv_dt)
                Uc = self.U0[i, j] - a * self.R[i, j]
                self.U[i, j] = Uc
                if last:
                    self.U0[i, j] = Uc
                self._primitive_cell(i, j, last, cfl)
        return total

    def stage_smoothing_on(self) -> tuple[int, int]:
        return int(self.eps[0] > 0.0), int(self.eps[1] > 0.0)

    # --- forces ------------------------------------------------------------------------------
    @ti.kernel
    def _wall_forces(self, c: ti.f64, s: ti.f64, xea: ti.f64, pinf: ti.f64):
        self.forces[0] = 0.0
        self.forces[1] = 0.0
        self.forces[2] = 0.0
        # in i order on the calling thread: a parallel loop's atomic adds sum in a different order from
        # call to call, so a replayed step (checkpoint and restore) gave forces 5e-15 apart
        ti.loop_config(serialize=True)
        for i in range(self.ni):
            p = self.W[i, 0][2] - pinf
            S = self.Sj[i, 0]  # body outward normal (into the fluid), scaled by face length
            fx = -p * S[0]
            fy = -p * S[1]
            rb = self.Xj_b[i, 0] - vec2(xea, 0.0)
            rx = c * rb[0] - s * rb[1]
            ry = s * rb[0] + c * rb[1]
            self.forces[0] += fx
            self.forces[1] += fy
            self.forces[2] += rx * fy - ry * fx

    def wall_forces(self) -> np.ndarray:
        """``(Fx, Fy, Mz)`` on the section from the wall pressure (``W`` must be current); ``Mz``
        counter-clockwise about the current elastic axis."""
        m = self.motion
        self._wall_forces(float(np.cos(m["theta"])), float(np.sin(m["theta"])), m["x_ea"], float(self.Winf[None][3]))
        return self.forces.to_numpy()

    # --- sequences of kernels ---------------------------------------------------------------
    def begin_pseudo(self, cfl: float) -> None:
        """Primitives, pseudo-time step and ``U0 = U`` before the first pseudo-iteration."""
        self.primitives(1, cfl)

    def pseudo_iteration(self, cfl: float, phi: float = 0.0, inv_dt: float = 0.0, forced: bool = False) -> float:
        """One five-stage pseudo-time iteration (module notes); returns the RMS of ``R*_rho / A``
        at its first stage.  Expects ``U0 = U`` and ``W``, ``dtau`` current (:meth:`begin_pseudo`,
        or the previous iteration); negative density or pressure sets ``self.bad``."""
        si, sj = self.stage_smoothing_on()
        if self.serial:
            ssq = self.iteration_serial(phi, inv_dt, int(forced), cfl, si, sj)
            return float(np.sqrt(ssq / (self.ni * self.nj)))
        norm = 0.0
        for k in range(5):
            ssq = self.stage(RK5_ALPHA[k], RK5_BETA[k], phi, inv_dt, int(forced), int(k == 4), cfl, si, sj)
            if k == 0:
                norm = float(np.sqrt(ssq / (self.ni * self.nj)))
        return norm

    def take_bad(self) -> bool:
        """Whether a negative density or pressure (or NaN) was seen since the last call."""
        b = bool(self.bad[None])
        self.bad[None] = 0
        return b
