"""``euler3d``: the 3D Euler flow solver plugin (a wing in its normal modes, on a deforming O-H grid).

Coupling
--------
The structure is a case's modal model (:func:`benchsuite.structure.modal_structure`): generalised
coordinates ``q`` (dimensionless, the mode shapes in metres) in the structure's time
:math:`\\tau = \\omega_{ref} t`.  The grid is in root chords ``L`` (the case's ``length_unit``) and
the flow's time in :math:`L / U_\\infty`, so with the case's scales
(:class:`~benchsuite_plugins.flow.euler3d.scaling.WingScaling`)

.. math::
    t_f = r \\tau, \\qquad r = \\frac{U}{L \\omega_{ref}} = \\frac{V^* b_s \\sqrt{\\mu}}{L}, \\qquad
    \\Delta t_f = r \\Delta\\tau .

At amplitudes ``q`` the grid is :math:`X_0 + \\sum_i q_i \\xi_i` (:func:`~benchsuite_plugins.flow.euler3d.modes.deform`,
the volume mode fields of :func:`~benchsuite_plugins.flow.euler3d.modes.volume_modes`); its velocity
enters through the volumes the faces sweep between time levels, which satisfy the geometric
conservation law of the BDF scheme (:mod:`~benchsuite_plugins.flow.euler3d.kernels`), so ``qdot``
is not needed.  The forces returned are the modal structure's,
:math:`F_i / (m_1 \\omega_{ref}^2) = s\\, C_i` with
:math:`C_i = -\\oint (p - p_\\infty)/q_\\infty\\, \\hat\\phi_i \\cdot n\\, d\\hat S`
(:func:`~benchsuite_plugins.flow.euler3d.forces.generalized_forces`) and ``s`` the scaling's
:meth:`~benchsuite_plugins.flow.euler3d.scaling.WingScaling.force_scale` (its density basis the
setting ``density_basis``).

Time stepping
-------------
Each ``advance`` is one BDF2 step in physical time (BDF1 for the first; ``time_order = 3``: BDF3
from the third step, started by a BDF1 and a BDF2 step: the trapezoidal start of euler2d needs the
face speeds at :math:`t_n`, which the swept-volume form does not have at the first step, so the
3D BDF3 start is second-order and says so here), the shared
:func:`~benchsuite_plugins.flow.fv.dual_time.bdf_step` coefficients, solved by dual time stepping:
five-stage pseudo-time iterations (:meth:`Euler3DKernels.pseudo_iteration`) with the physical-time
term point-implicit, until the RMS density residual of the unsteady equations falls by
``pseudo_tol`` from its value at the initial guess (the linear extrapolation
:math:`2 U^n - U^{n-1}`, from the third step on), at most ``pseudo_max_iter`` iterations; they go to
``counters.pseudo_iterations``.

Pseudo-time acceleration, measured: implicit residual smoothing along ``i``, ``j`` and ``k``
(the kernels' constant-coefficient Jameson-Baker smoothing, the setting ``smoothing``) did not pay
here.  Coarse mesh, M 0.901, V* 0.37, N = 50, steps 4-8 of a bending-torsion motion from rest, at
38748e4+ on this 2-core machine (loaded by a 2-worker sweep): CFL 2.5 without smoothing 86-91
iterations a step; CFL 4 with 0.5, 125-134; CFL 6 with 0.8, 176-183; CFL 8 with 1.0, 199-300; CFL
3.2 with 0.2, 83-86.  Without smoothing the count falls as 1/CFL: 67-71 at CFL 3.2, 59-64 at 3.6,
53-57 at 4.0 (2.2 s a step).  So the default is the plain five-stage scheme at CFL 3.5 and the
smoothing is off.

The FAS multigrid (:mod:`~benchsuite_plugins.flow.euler3d.multigrid`; the setting ``multigrid``,
levels, 1 the default) halves the count but not the cost.  The same case and motion (M 0.901, V* 0.37,
N = 50, 12 steps of a prescribed bending-torsion motion from rest), one process, in turn, at
0b4d035 + the multigrid, under a 2-worker sweep: single grid 46-114 iterations a step, 54.5 over
steps 9-12 at 2.48 s a step (1.95 s when it ran again last); two levels (coarse CFL 1.0) 21-45
cycles, 24 over steps 9-12 at 2.89 s a step; three levels 19-39 and 23 at 2.71 s.  A cycle is two
five-stage iterations and a residual on the fine level besides the coarse levels' work, some 2.5
single-grid iterations.  What did not help (steps 1-8): coarse CFL 1.5, two levels 20-41 cycles but
three stall at 59; coarse CFL 2, two levels 36-43; coarse CFL 3 diverges at the first step (the coarse
level alone converges at CFL 3: the forced problem is what fails); no post-smoothing sweep, two
levels stall at 160 cycles and three diverge; the fine level's residual smoothing (CFL 6, 0.8) with
two or three levels, 57-85 cycles at 13.5-15 s a step.  Presumably the explicit smoother leaves
high frequencies across the wall's thin cells that the coarse levels cannot correct (semi-coarsening
or line-implicit smoothing would be the next things to try; not measured).  At ``multigrid`` 1 the
code path is the single grid's, bit for bit (five steps on a small grid at 0b4d035 and after: the
same SHA-256 of the forces), so the multigrid settings are ``keyed_at_default=False`` and stored
units keep their keys.

Steady state
------------
The starting flow is the steady solution of the undeformed wing at ``alpha0`` (local time
stepping, the same five-stage scheme), run until the residual falls by ``steady_drop``, and kept
under ``$BENCHSUITE_CACHE_DIR/euler3d/`` keyed by the code, the mesh, the flow condition and the
settings that change it (:func:`~benchsuite_plugins.flow.fv.dual_time.save_steady`).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from benchsuite.api import BenchsuiteError, Case, RunSetup, Setting
from benchsuite.hookspecs import hookimpl
from benchsuite.progress import note
from benchsuite.provenance import git_commit
from benchsuite_plugins.flow.euler3d import code_digest
from benchsuite_plugins.flow.euler3d.mesh import LEVELS, make_mesh
from benchsuite_plugins.flow.euler3d.scaling import DENSITY_SETTING, WingScaling
from benchsuite_plugins.flow.fv.driver import (
    DualTimeSolver,
    FlowDivergedError,
    check_settings,
    common_settings,
    steady_iterations,
)
from benchsuite_plugins.flow.fv.dual_time import bdf_step
from benchsuite_plugins.flow.fv.taichi_setup import ensure_taichi

__all__ = ["Euler3D", "FlowDivergedError", "benchsuite_flow_solvers"]

SCHEME_VERSION = "jst-rk5-3d-1"  # a label of the discretisation in stored units' configurations
MACH_RANGE = (0.3, 1.3)
Q_INF = 0.5  # the free stream's dynamic pressure in the flow's units (rho = 1, |u| = 1)


class Euler3D(DualTimeSolver):
    """Cell-centred JST finite-volume Euler solver on a deforming O-H grid, Taichi kernels on the CPU."""

    name: ClassVar[str] = "euler3d"
    description: ClassVar[str] = (
        "3-D Euler (JST, dual-time BDF2, deforming O-H grid with swept-volume GCL) in Taichi; modal wing"
    )
    settings_spec: ClassVar[dict[str, Setting]] = {
        "mesh": Setting("coarse", "mesh level", tuple(LEVELS)),
        "density_basis": DENSITY_SETTING,
        "cfl": Setting(3.5, "pseudo-time CFL number of the five-stage scheme"),
        "smoothing": Setting(0.0, "implicit residual smoothing coefficient, the same along i, j and k (0: off)"),
        "time_order": Setting(2, "order in physical time: BDF1, BDF2, or BDF3 (3: started by a BDF1 and a BDF2 "
                              "step, so the start is second-order)", (1, 2, 3)),
        # the multigrid's settings came after stored units; at their defaults the numerics are the
        # single-grid code's, bit for bit, so stored configurations leave them out there
        "multigrid": Setting(1, "FAS multigrid levels of the pseudo-time iterations of a physical step (1: single "
                                "grid; measured not to pay yet, see the module notes)", keyed_at_default=False),
        "cycle": Setting("v", "multigrid cycle", ("v", "w"), keyed_at_default=False),
        "coarse_cfl": Setting(1.0, "pseudo-time CFL number on the multigrid coarse levels (above 1 the cycle "
                                   "diverges on the coarse mesh)", keyed_at_default=False),
        "coarse_e2": Setting(0.15, "first-order dissipation coefficient of the coarse levels",
                             keyed_at_default=False),
        "extrapolation": Setting(1, "initial guess of each step's pseudo-iterations: 1, linear in time "
                                    "(2 U^n - U^n-1); 0, U^n", (0, 1)),
        **common_settings("euler3d", pseudo_max_iter=300, steady_drop=1.0e-5, steady_max_iter=20000),
    }

    def __init__(self, **settings: Any) -> None:
        super().__init__(**settings)
        check_settings(self.name, self.settings)
        s = self.settings
        if int(s["multigrid"]) < 1 or s["coarse_cfl"] <= 0 or s["coarse_e2"] < 0:
            raise BenchsuiteError("euler3d: multigrid must be >= 1, coarse_cfl positive and coarse_e2 non-negative")
        self.kernels = None
        self.mesh = None
        self.mach: float | None = None
        self.steady_info: dict = {}
        self.step_log: list[tuple[int, float]] = []
        self._run: dict | None = None
        self._case_key: tuple | None = None

    # --- FlowSolver interface ---------------------------------------------------------------
    def prepare(self, case: Case, mach: float) -> None:
        self.prepare_grid(case, mach)

    def prepare_grid(self, case: Case, mach: float, **grid_changes) -> None:
        """:meth:`prepare` on the mesh level with some :class:`~benchsuite_plugins.flow.euler3d.mesh.GridSpec`
        fields changed (a small grid for the tests: ``ni=32, nj=8, ...``)."""
        from benchsuite_plugins.flow.euler3d.forces import wall_face_modes
        from benchsuite_plugins.flow.euler3d.modes import case_mode_fields
        from benchsuite_plugins.flow.euler3d.multigrid import Multigrid3D

        mach = float(mach)
        if not (MACH_RANGE[0] <= mach <= MACH_RANGE[1]):
            raise BenchsuiteError(
                f"euler3d: Mach {mach:g} outside the supported range [{MACH_RANGE[0]}, {MACH_RANGE[1]}]"
            )
        if case.structure.get("kind") != "modal" or not case.structure.get("mode_shapes"):
            raise BenchsuiteError(f"euler3d: case {case.name!r} is not a modal wing with mode_shapes "
                                  "([structure] kind = \"modal\", mode_shapes = ...)")
        key = (case.name, case.source, self.settings["mesh"], self.settings["multigrid"], self.settings["cycle"],
               tuple(sorted(grid_changes.items())))
        if self._case_key != key:
            ensure_taichi(arch=self.settings["arch"])
            t0 = time.perf_counter()
            mesh = make_mesh(self.settings["mesh"], **grid_changes)
            note(f"euler3d: {mesh.level} mesh, {mesh.ni} x {mesh.nj} x {mesh.nk} = {mesh.n_cells} cells "
                 f"({time.perf_counter() - t0:.1f} s)")
            t0 = time.perf_counter()
            _, fields = case_mode_fields(case, mesh)
            self.mesh = mesh
            self.fields = fields
            self.face_modes = wall_face_modes(fields, mesh.k_tip)
            self.mg = Multigrid3D(mesh.X, mesh.k_tip, self.settings["multigrid"], self.settings["cycle"])
            self.kernels = self.mg.fine
            self._case_key = key
            note(f"euler3d: {fields.shape[0]} modes onto the grid and kernels of {self.mg.n_levels} level(s) set up "
                 f"({time.perf_counter() - t0:.1f} s; Taichi compiles each kernel at its first call, cached after)")
        k = self.kernels
        s = self.settings
        self.mg.set_dissipation(s["k2"], s["k4"], s["coarse_e2"])
        k.set_smoothing(s["smoothing"], s["smoothing"], s["smoothing"])
        self.mach = mach
        self.alpha0 = math.radians(float(s["alpha0"]))
        self.Winf = self.mg.set_freestream(mach, self.alpha0)
        k.set_grid(self.mesh.X)
        info = self.steady_state()
        note(f"euler3d: steady state at M {mach:g}: cl {info['cl']:+.4f}, cd {info['cd']:.5f}, "
             + ("from the cache" if info.get("cached") else
                f"{info['iterations']} iterations, residual drop {info['residual_drop']:.1e}, "
                f"{info['wall_time_s']:.1f} s"))

    def start(self, run: RunSetup) -> NDArray:
        from benchsuite_plugins.flow.euler3d.modes import deform

        if self.kernels is None:
            raise BenchsuiteError("euler3d: start() before prepare()")
        scaling = WingScaling.from_structure(run.structure, self.settings["density_basis"])
        vstar, mu = float(run.vstar), float(run.structure.mu)
        ratio = scaling.speed_ratio(vstar, mu)
        if not (ratio > 0 and run.dt > 0):
            raise BenchsuiteError("euler3d: vstar, mu and dt must be positive")
        q0 = self._amplitudes(run.q0)
        k = self.kernels
        self._X = deform(self.mesh.X, self.fields, q0, where="at the start")
        self.mg.set_grid(self._X)
        k.U.from_numpy(self._steady_U)
        k.Un.copy_from(k.U)
        self._run = dict(vstar=vstar, mu=mu, dt=float(run.dt) * ratio, force_scale=scaling.force_scale(vstar, mu),
                         have_prev=False, steps=0)
        self.step_log = []
        k.take_bad()
        k.primitives(0, 0.0)
        return self.generalized_forces()

    def advance(self, q: NDArray, qdot: NDArray) -> NDArray:
        if self._run is None:
            raise BenchsuiteError("euler3d: advance() before start()")
        with self._timed():
            return self._bdf_step(self._amplitudes(q))

    _STATE = ("U", "Un", "Unm1", "Unm2", "vn", "vnm1", "vnm2", "X", "dVi", "dVj", "dVk")

    _COARSE_STATE = ("X", "dVi", "dVj", "dVk")  # a coarse level's grid and its swept-volume history

    def checkpoint(self) -> object:
        k = self.kernels
        coarse = [{name: getattr(c, name).to_numpy() for name in self._COARSE_STATE} for c in self.mg.levels[1:]]
        return dict({name: getattr(k, name).to_numpy() for name in self._STATE}, coarse=coarse,
                    run=dict(self._run), Xnp=self._X.copy(), n_log=len(self.step_log))

    def restore(self, token: object) -> None:
        k = self.kernels
        for name in self._STATE:
            getattr(k, name).from_numpy(token[name])
        for c, saved in zip(self.mg.levels[1:], token["coarse"]):
            for name in self._COARSE_STATE:
                getattr(c, name).from_numpy(saved[name])
            c._geometry()
        k._geometry()
        self._X = token["Xnp"].copy()
        self._run = dict(token["run"])
        del self.step_log[token["n_log"]:]
        k.primitives(0, 0.0)

    def step_seconds(self) -> float | None:
        """2.64 s a fluid solve on the coarse mesh: the main job's mean (``benchsuite run --case
        agard445.6 --scheme hlm4``: 424 solves, 55 five-stage iterations each at CFL 3.5, 1121 s on two
        threads of this 2-core Xeon guest with a 2-worker sweep beside it, at eed5b18); the finer
        levels scaled by their cells (8x, 64x): an estimate, their iterations a step differ."""
        return 2.64 * {"coarse": 1.0, "medium": 8.0, "fine": 64.0}[self.settings["mesh"]]

    def describe(self) -> str:
        s = self.settings
        return (f"{self.description}; mesh {s['mesh']}, CFL {s['cfl']}, density basis {s['density_basis']}, "
                f"pseudo tol {s['pseudo_tol']:g} (cap {s['pseudo_max_iter']})")

    # --- steady state -----------------------------------------------------------------------
    def steady_key(self) -> str:
        """The cache key: the code (:func:`code_digest`), the mesh, the flow condition and the
        settings that change the state returned."""
        s = self.settings
        payload = dict(code=code_digest(), mesh=self.mesh.digest(), level=self.mesh.level,
                       mach=round(self.mach, 12), alpha0=round(float(s["alpha0"]), 12), k2=s["k2"], k4=s["k4"],
                       steady_drop=s["steady_drop"], cfl=s["cfl"], smoothing=s["smoothing"],
                       **({} if s["arch"] == "cpu" else {"arch": s["arch"]}))   # another backend's round-off
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20]

    def steady_shape(self) -> tuple[int, ...]:
        """The steady state's array shape (cells by conserved variables)."""
        return (self.mesh.ni, self.mesh.nj, self.mesh.nk, 5)

    def _converge_steady(self) -> tuple[np.ndarray, dict]:
        s = self.settings
        k = self.kernels
        t0 = time.perf_counter()
        it, r, r0 = steady_iterations(k, self.Winf, s["cfl"], s["steady_drop"], s["steady_max_iter"],
                                      f"euler3d (Mach {self.mach:g}, alpha0 {s['alpha0']:g} deg)", every=250)
        k.primitives(0, 0.0)
        self._X = self.mesh.X
        info = dict(self.coefficients(), iterations=it, residual_drop=r / r0, key=self.steady_key(),
                    code=code_digest(), computed_at=git_commit(), mach=self.mach, alpha0=float(s["alpha0"]),
                    level=self.mesh.level, wall_time_s=time.perf_counter() - t0)
        return k.U.to_numpy(), info

    # --- motion, forces -------------------------------------------------------------------------
    def _amplitudes(self, q) -> NDArray:
        q = np.asarray(q, dtype=float)
        n = self.fields.shape[0]
        if q.shape != (n,):
            raise BenchsuiteError(f"euler3d: expects {n} modal amplitudes, got shape {q.shape}")
        return q

    def wall_pressure(self) -> NDArray:
        """Pressure of the wall cells ``(i, 0, k)``, ``k < k_tip``, of the current flow."""
        return self.kernels.W.to_numpy()[:, 0, : self.mesh.k_tip, 3]

    def modal_coefficients(self) -> NDArray:
        """:math:`C_i` of the module notes on the current (deformed) grid."""
        from benchsuite_plugins.flow.euler3d.forces import generalized_forces

        p_inf = float(self.Winf[4])
        return generalized_forces(self._X[:, :2], self.mesh.k_tip, self.wall_pressure(), p_inf,
                                  self.face_modes) / Q_INF

    def coefficients(self) -> dict[str, float]:
        """``cl`` and ``cd`` of the half wing on its planform area (the wall faces' pressure force,
        normal to and along the free stream), of the current flow and grid."""
        from benchsuite_plugins.flow.euler3d.quality import face_vectors

        _, Sj, _ = face_vectors(self._X[:, :2])
        S = Sj[:, 0, : self.mesh.k_tip]
        dp = self.wall_pressure() - float(self.Winf[4])
        Fx, _, Fz = (-dp[..., None] * S).sum(axis=(0, 1))
        area = _planform_area(self.mesh)
        a = self.alpha0
        return dict(cl=float((-Fx * math.sin(a) + Fz * math.cos(a)) / (Q_INF * area)),
                    cd=float((Fx * math.cos(a) + Fz * math.sin(a)) / (Q_INF * area)))

    def generalized_forces(self) -> NDArray:
        return self._run["force_scale"] * self.modal_coefficients()

    # --- one physical step ----------------------------------------------------------------------
    def _bdf_step(self, q: NDArray) -> NDArray:
        from benchsuite_plugins.flow.euler3d.kernels import BDF_SWEPT_WEIGHTS, FoldedCellError
        from benchsuite_plugins.flow.euler3d.modes import deform, folds_text

        s = self.settings
        k = self.kernels
        run = self._run
        step = run["steps"] + 1
        order = int(s["time_order"])
        bdf = bdf_step(min(order, 2) if run["steps"] < 2 else order, run["steps"], run["have_prev"])
        used = 1 if bdf.phi == 1.0 else (2 if bdf.phi == 1.5 else 3)
        extrapolate = int(s["extrapolation"]) if run["steps"] >= 2 else 0
        k.new_step(bdf.c1, bdf.c2, bdf.c3, extrapolate)
        X = deform(self.mesh.X, self.fields, q, check=False)
        try:
            self.mg.move_grid(X)               # checks every level's volumes
        except FoldedCellError as exc:
            raise BenchsuiteError(f"{folds_text(q, f'at physical step {step}')}: {exc}") from None
        self._X = X
        inv_dt = 1.0 / run["dt"]
        self.mg.face_speeds(*BDF_SWEPT_WEIGHTS[used], inv_dt)
        cfl = s["cfl"]
        k.begin_pseudo(cfl)
        r0, r, n_it = None, 0.0, 0
        for n_it in range(1, int(s["pseudo_max_iter"]) + 1):
            r = self.mg.cycle(cfl, bdf.phi, inv_dt, s["coarse_cfl"])
            r0 = max(r, 1e-300) if r0 is None else r0
            if self.mg.take_bad() or not math.isfinite(r) or r > 1e3 * r0:
                raise FlowDivergedError(
                    f"euler3d: physical step {step} diverged in pseudo time (iteration {n_it}, residual {r:.3e}, "
                    f"q = {np.asarray(q).round(6).tolist()})")
            if r <= s["pseudo_tol"] * r0 and n_it > 1:
                break
        self.counters.pseudo_iterations += n_it
        self.counters.fluid_solves += 1
        self.log_step(n_it, r, r0)
        run["have_prev"] = True
        run["steps"] = step
        return self.generalized_forces()


def _planform_area(mesh) -> float:
    """The half wing's planform area in grid units (root chords squared), from its wall nodes'
    projection on the plane ``z = 0``: the upper surface's faces from the root to the geometric tip
    (``k < k_wing``; the closed cap beyond it is not reference area)."""
    X = mesh.X[:, 0, : mesh.k_wing + 1]
    ni = mesh.ni
    up = X[: ni // 2 + 1]
    x, y = up[..., 0], up[..., 1]
    # shoelace on each quadrilateral of the upper surface's (x, y) projection
    a = 0.5 * ((x[1:, :-1] - x[:-1, 1:]) * (y[1:, 1:] - y[:-1, :-1])
               - (x[1:, 1:] - x[:-1, :-1]) * (y[1:, :-1] - y[:-1, 1:]))
    return float(abs(a.sum()))


@hookimpl
def benchsuite_flow_solvers():
    return [Euler3D]
