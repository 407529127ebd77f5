"""``euler2d``: the Euler flow solver plugin (a pitching and plunging section on a rigidly moving O-grid).

Coupling
--------
The structure's generalised coordinates are those of the typical section, ``q = [h/b, alpha]``
(``h`` positive down, ``alpha`` nose-up, radians) in the structure's time :math:`\\tau = \\omega_\\alpha t`.
The flow's time is :math:`t_f = U_\\infty t / c` (module :mod:`~benchsuite_plugins.flow.euler2d.physics`),
so with the convective time in semichords :math:`s = U t / b = k_s \\tau`,
:math:`k_s = V^* \\sqrt{\\mu}`:

.. math::
    t_f = \\frac{s}{2} = \\frac{k_s}{2} \\tau, \\qquad
    \\Delta t_f = \\frac{k_s}{2} \\Delta \\tau, \\qquad
    \\frac{d}{dt_f} = \\frac{2}{k_s} \\frac{d}{d\\tau}.

The grid turns by :math:`\\theta = -\\alpha` (counter-clockwise positive) about the elastic axis at
:math:`x_{ea}/c = (1 + a)/2` and translates by :math:`-h`; its velocities are
:math:`\\dot\\theta_f = -\\frac{2}{k_s} \\alpha'` and :math:`\\dot y_{ea} = -\\frac{1}{k_s} (h/b)'` chords per
:math:`c/U`.  The forces returned are the typical section's generalised forces (Bisplinghoff, Ashley
& Halfman; :func:`benchsuite.structure.typical_section`)

.. math::
    F = \\frac{V^{*2}}{\\pi} \\begin{bmatrix} -c_l \\\\ 2 c_m \\end{bmatrix}, \\qquad
    c_l = \\frac{L}{q_\\infty c}, \\quad c_m = \\frac{M_{ea}}{q_\\infty c^2},

with lift normal to the free stream and :math:`M_{ea}` the nose-up pitching moment about the elastic
axis.

Time stepping
-------------
Each ``advance`` is one BDF2 step in physical time (BDF1 for the first; with ``time_order=3`` a
BDF3 step, :math:`(\\tfrac{11}{6} U^{n+1} - 3 U^n + \\tfrac32 U^{n-1} - \\tfrac13 U^{n-2}) / \\Delta t`,
started by a trapezoidal step and a BDF2 step, whose local errors :math:`O(\\Delta t^3)` keep the
start third-order: BDF1's :math:`O(\\Delta t^2)` would not; Hairer & Wanner, *Solving ODEs II*,
sec. III.1 and V.1, BDF3 is A(86 deg)-stable), solved by dual time stepping
(:mod:`~benchsuite_plugins.flow.euler2d.kernels`) accelerated by a four-level FAS multigrid V-cycle
(:mod:`~benchsuite_plugins.flow.euler2d.multigrid`): cycles until the RMS density residual of the
unsteady equations falls by ``pseudo_tol`` (default 0.01) from its value at the initial guess (the
linear extrapolation :math:`2 U^n - U^{n-1}`; from the third step on), at most ``pseudo_max_iter``
(default 150) cycles.  The cycles go to ``counters.pseudo_iterations`` (one cycle = one five-stage
iteration on each level).

The tolerance is a time-accuracy statement, checked by the slow test
``test_pseudo_tolerance_keeps_time_accuracy``: over a pitching-plunging cycle of the Isogai section
at its N = 40 time step, halving it changes c_l and c_m by less than 0.1 % of their ranges.  An
unconverged dual-time step is not a small random error: it lags the motion (20 single-grid
iterations per step are 1 % off), so the residual must fall.  A relative drop leaves each step an
error of about ``pseudo_tol`` times the extrapolated guess's, :math:`O(\\Delta t^2)`, and those
lags add up over a period to a first-order error in the flutter speed, so the tolerance must be
fine enough for the coupling's own error to show.  The default was 0.1 until that was measured on
the Isogai flutter point (coarse mesh, HLM4; ``reports/pseudo-tol/``): with 0.1, V_f* = 0.829861 /
0.830185 / 0.830363 at N = 40 / 80 / 160 (observed order 0.9, a floor near 1e-4); with 0.01,
0.830858 / 0.830402 / 0.830404, converged to 2e-6 between N = 80 and 160, at about twice the
cycles a step (16.1 against 7.9 at N = 80; the main job, N = 40, takes 18.5).  With one
post-smoothing sweep of the fine grid per cycle the multigrid made it fall by the former 0.1 in
some 10-25 cycles, on the coarse mesh from N = 40 down to N = 6 and on the medium mesh at N = 40
(Isogai, 1 deg pitch from rest; ``step_log`` keeps each step's cycles and residual drop).  Should a cycle still stall (its
residual above its start, or twice its minimum, after ``STALL_CYCLES`` cycles) or blow up, the step
is redone from its initial guess without the coarsest level, for the rest of the run
(``level_drops``); on the fine grid alone, a blow-up is a :class:`FlowDivergedError`.

Steady state
------------
The starting flow is the steady solution at ``alpha0`` (local time stepping, the fine grid's
smoother alone: the steady multigrid cycle diverges, the physical-time term is what keeps the
unsteady cycle stable), run until the residual falls by ``steady_drop``, and kept under
``$BENCHSUITE_CACHE_DIR/euler2d/`` keyed by a hash of the mesh, Mach number, angle and the settings
that change the converged solution.  In subsonic flow (NACA 0012 at M 0.3-0.7) the smoothed
five-stage scheme at CFL 6 grows a trailing-edge mode after a residual drop of about 1e-2; when it
diverges, the start-up begins again from the free stream with the plain five-stage scheme at
``STEADY_FALLBACK_CFL`` (which converges there: NACA 0012, M 0.5, 7244 iterations, cd = -3e-5),
and ``steady_info["smoother"]`` says which one converged.  What the mode is not (NACA 0012, M 0.5,
coarse mesh, measured at e8bdc4a): the wake cut of the ``i`` smoothing (a cyclic, Sherman-Morrison
smoothing diverged alike, at iteration 1300 against 1314; not kept), nor simply the CFL number
(CFL 4 with smoothing 0.8 diverges at 1567, smoothing 1.5 at CFL 6 at 774); CFL 3.5 with smoothing
0.4 converges, to a drop of 2e-6 in 6000 iterations.  The residual peaks in the wall cells at the
trailing edge.  The unsteady steps keep the smoothed
multigrid cycle, which the physical-time term stabilises (NACA 0012 pitching at M 0.5, k = 0.1,
N = 40: 8.1 cycles per step).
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
from benchsuite_plugins.flow.euler2d import code_digest
from benchsuite_plugins.flow.euler2d.mesh import AIRFOILS, LEVELS, make_mesh
from benchsuite_plugins.flow.fv.driver import (
    DualTimeSolver,
    FlowDivergedError,
    check_settings,
    common_settings,
    steady_iterations,
)
from benchsuite_plugins.flow.fv.dual_time import bdf_step
from benchsuite_plugins.flow.fv.taichi_setup import ensure_taichi

__all__ = ["Euler2D", "FlowDivergedError", "benchsuite_flow_solvers"]

SCHEME_VERSION = "jst-rk5-irs-1"  # a label of the discretisation in stored units' configurations (the steady
# cache is keyed by the code itself, code_digest)
MACH_RANGE = (0.05, 1.5)
STEADY_FALLBACK_CFL = 2.5  # the plain five-stage scheme's CFL when the smoothed one diverges
STALL_CYCLES = 15  # from this cycle on, a step whose residual is above its start, or twice its
# minimum, has stalled (see Euler2D._pseudo_solve)


class Euler2D(DualTimeSolver):
    """Cell-centred JST finite-volume Euler solver on a moving O-grid, Taichi kernels on the CPU."""

    name: ClassVar[str] = "euler2d"
    description: ClassVar[str] = (
        "2-D Euler (JST, dual-time BDF2, rigid ALE O-grid) in Taichi; pitch-plunge typical section"
    )
    settings_spec: ClassVar[dict[str, Setting]] = {
        "mesh": Setting("coarse", "mesh level", tuple(LEVELS)),
        "cfl": Setting(6.0, "pseudo-time CFL number of the five-stage scheme with residual smoothing"),
        "multigrid": Setting(4, "multigrid levels of the pseudo-time iterations of a physical step (1: single grid)"),
        "cycle": Setting("v", "multigrid cycle", ("v", "w")),
        "coarse_cfl": Setting(3.0, "pseudo-time CFL number on the multigrid coarse levels"),
        "coarse_smoothing": Setting(0.0, "implicit residual smoothing coefficient on the coarse levels"),
        "coarse_e2": Setting(0.15, "first-order dissipation coefficient of the coarse levels"),
        "smoothing": Setting(0.8, "implicit residual smoothing coefficient (0: off)"),
        "time_order": Setting(2, "order in physical time: BDF1, BDF2, or BDF3 (3: started by a trapezoidal and a "
                              "BDF2 step, so that the start is third-order too)", (1, 2, 3)),
        "extrapolation": Setting(1, "order of the polynomial extrapolation in time that starts each step's "
                                    "pseudo-iterations (0: from U^n)", (0, 1, 2, 3)),
        **common_settings("euler2d", pseudo_max_iter=150, steady_drop=1.0e-6, steady_max_iter=30000),
    }

    def __init__(self, **settings: Any) -> None:
        super().__init__(**settings)
        check_settings(self.name, self.settings)
        self.kernels = None
        self.mesh = None
        self.mach: float | None = None
        self.x_ea = 0.5
        self.steady_info: dict = {}
        self.step_log: list[tuple[int, float]] = []
        self.level_drops: list[tuple[int, int, str]] = []  # (step, levels left, why) of each dropped level
        self._run: dict | None = None
        self._far_field: float | None = None  # the mesh level's own, unless setup_section moves it for its call

    # --- FlowSolver interface ---------------------------------------------------------------
    def prepare(self, case: Case, mach: float) -> None:
        mach = float(mach)
        if not (MACH_RANGE[0] < mach < MACH_RANGE[1]):
            raise BenchsuiteError(
                f"euler2d: Mach {mach:g} outside the supported range ({MACH_RANGE[0]}, {MACH_RANGE[1]})"
            )
        if not case.airfoil:
            raise BenchsuiteError(f"euler2d: case {case.name!r} names no airfoil (known: {', '.join(AIRFOILS)})")
        if case.structure.get("kind", "typical-section") != "typical-section" or "a" not in case.structure:
            raise BenchsuiteError(f"euler2d: case {case.name!r} is not a typical section with an elastic axis 'a'")
        t0 = time.perf_counter()
        mesh = make_mesh(case.airfoil, self.settings["mesh"], self._far_field)
        note(f"euler2d: {case.airfoil} {mesh.level} mesh, {mesh.ni} x {mesh.nj} cells ({time.perf_counter() - t0:.1f} s)")
        self.x_ea = 0.5 * (1.0 + float(case.structure["a"]))
        t0 = time.perf_counter()
        self._setup(mesh, mach)
        note(f"euler2d: kernels and {len(self.mg.levels)} multigrid levels set up ({time.perf_counter() - t0:.1f} s; "
             "Taichi compiles each kernel at its first call, cached after)")
        info = self.steady_state()
        note(f"euler2d: steady state at M {mach:g}: cl {info['cl']:+.4f}, cd {info['cd']:.5f}, "
             + ("from the cache" if info.get("cached") else
                f"{info['iterations']} iterations, residual drop {info['residual_drop']:.1e}, {info['wall_time_s']:.1f} s"))

    def start(self, run: RunSetup) -> NDArray:
        if self.kernels is None:
            raise BenchsuiteError("euler2d: start() before prepare()")
        ks = float(run.vstar) * math.sqrt(float(run.structure.mu))
        if not (ks > 0 and run.dt > 0):
            raise BenchsuiteError("euler2d: vstar, mu and dt must be positive")
        k = self.kernels
        k.U.from_numpy(self._steady_U)
        k.copy(k.Un, k.U)
        self._run = dict(ks=ks, vstar=float(run.vstar), dt=float(run.dt) * ks / 2.0, have_prev=False, steps=0)
        self.step_log = []
        self.level_drops = []
        self.mg.active = len(self.mg.levels)
        self.mg.take_bad()  # a run starts clean whatever the last one left
        self._move(run.q0, run.qdot0)
        k.primitives(0, 0.0)
        return self.generalized_forces()

    def advance(self, q: NDArray, qdot: NDArray) -> NDArray:
        if self._run is None:
            raise BenchsuiteError("euler2d: advance() before start()")
        with self._timed():
            F = self._bdf_step(q, qdot)
        return F

    def checkpoint(self) -> object:
        k = self.kernels
        return dict(U=k.U.to_numpy(), Un=k.Un.to_numpy(), Unm1=k.Unm1.to_numpy(), Unm2=k.Unm2.to_numpy(),
                    run=dict(self._run), motion=dict(k.motion), n_log=len(self.step_log), levels=self.mg.active)

    def restore(self, token: object) -> None:
        k = self.kernels
        k.U.from_numpy(token["U"])
        k.Un.from_numpy(token["Un"])
        k.Unm1.from_numpy(token["Unm1"])
        k.Unm2.from_numpy(token["Unm2"])
        self._run = dict(token["run"])
        self.mg.active = token["levels"]
        m = token["motion"]
        self.mg.set_motion(m["theta"], m["theta_dot"], (m["vx"], m["vy"]), m["x_ea"])
        k.primitives(0, 0.0)

    def step_seconds(self) -> float | None:
        """0.22 s a physical step on the coarse mesh (the main job's mean: 18.5 multigrid cycles at the
        default ``pseudo_tol``, 2-vCPU AMD EPYC guest, at d906e2d); the finer levels scaled by their
        cells (4x, 16x): an estimate, their cycles a step differ."""
        return 0.22 * {"coarse": 1.0, "medium": 4.0, "fine": 16.0}[self.settings["mesh"]]

    def describe(self) -> str:
        s = self.settings
        return (f"{self.description}; mesh {s['mesh']}, CFL {s['cfl']}, IRS {s['smoothing']}, "
                f"pseudo tol {s['pseudo_tol']:g} (cap {s['pseudo_max_iter']})")

    # --- set-up -------------------------------------------------------------------------------
    def _setup(self, mesh, mach: float, transparent_wall: bool = False) -> None:
        from benchsuite_plugins.flow.euler2d.multigrid import Multigrid

        s = self.settings
        same = (self.kernels is not None and self.mesh is mesh
                and bool(self.kernels.transparent_wall) == bool(transparent_wall))
        if not same:
            ensure_taichi(arch=s["arch"])
            self.mg = Multigrid(mesh, s["multigrid"], s["cycle"], transparent_wall=transparent_wall)
            self.kernels = self.mg.fine
            self.mesh = mesh
        mg = self.mg
        mg.set_dissipation(s["k2"], s["k4"], s["coarse_e2"])
        mg.set_smoothing(s["smoothing"], s["coarse_smoothing"])
        self.mach = mach
        self.alpha0 = math.radians(float(s["alpha0"]))
        self.Winf = mg.set_freestream(mach, self.alpha0)
        mg.set_motion(0.0, 0.0, (0.0, 0.0), self.x_ea)

    def setup_section(self, airfoil: str, mach: float, a: float = -0.5, far_field: float | None = None) -> None:
        """Prepare without a :class:`Case` (validation tests): section, Mach, elastic axis ``a``, and
        optionally the far-field radius in chords (default: the mesh level's, 100)."""
        self._far_field = None if far_field is None else float(far_field)
        case = Case(name="section", structure=dict(kind="typical-section", a=a), mach=mach,
                    default_solver=self.name, vstar=1.0, airfoil=airfoil)
        try:
            self.prepare(case, mach)
        finally:
            self._far_field = None  # a later prepare() builds the level's own mesh again

    def steady_key(self) -> str:
        """The steady-state cache key: the code that computes it (:func:`code_digest`), the mesh, the
        flow condition and every setting that changes the state returned (the steady iterations'
        CFL and smoothing decide which iterate within ``steady_drop`` it is)."""
        s = self.settings
        payload = dict(code=code_digest(), mesh=self.mesh.digest(), airfoil=self.mesh.airfoil,
                       level=self.mesh.level, mach=round(self.mach, 12), alpha0=round(float(s["alpha0"]), 12),
                       k2=s["k2"], k4=s["k4"], steady_drop=s["steady_drop"], cfl=s["cfl"], smoothing=s["smoothing"],
                       **({} if s["arch"] == "cpu" else {"arch": s["arch"]}))   # another backend's round-off
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:20]

    def steady_shape(self) -> tuple[int, ...]:
        """The steady state's array shape (cells by conserved variables)."""
        return (self.mesh.ni, self.mesh.nj, 4)

    def _converge_steady(self) -> tuple[np.ndarray, dict]:
        s = self.settings
        k = self.kernels
        t0 = time.perf_counter()
        try:
            it, r, r0 = self._steady_iterations(s["cfl"], s["smoothing"])
            smoother = f"five-stage, CFL {s['cfl']:g}, residual smoothing {s['smoothing']:g}"
        except FlowDivergedError:
            if s["smoothing"] <= 0.0:
                raise
            # the smoothed scheme at a large CFL can grow a trailing-edge mode in subsonic flow
            # (NACA 0012, M 0.3-0.7): start again with the plain five-stage scheme at its own CFL
            it, r, r0 = self._steady_iterations(STEADY_FALLBACK_CFL, 0.0)
            smoother = f"five-stage, CFL {STEADY_FALLBACK_CFL:g}, no residual smoothing (fallback)"
        finally:
            self.mg.set_smoothing(s["smoothing"], s["coarse_smoothing"])
        k.primitives(0, 0.0)
        info = dict(self.coefficients(), iterations=it, residual_drop=r / r0, smoother=smoother, key=self.steady_key(),
                    code=code_digest(), computed_at=git_commit(),
                    mach=self.mach, alpha0=float(s["alpha0"]), airfoil=self.mesh.airfoil, level=self.mesh.level,
                    far_field=float(self.mesh.far_field), wall_time_s=time.perf_counter() - t0)
        return k.U.to_numpy(), info

    def _steady_iterations(self, cfl: float, smoothing: float) -> tuple[int, float, float]:
        """Steady iterations on the fine grid from the free stream, until the residual falls by
        ``steady_drop`` (single grid: the steady multigrid cycle is not robust):
        ``(iterations, residual, initial residual)``; FlowDivergedError otherwise."""
        s = self.settings
        self.kernels.set_smoothing(smoothing, smoothing)
        return steady_iterations(self.kernels, self.Winf, cfl, s["steady_drop"], s["steady_max_iter"],
                                 f"euler2d (Mach {self.mach:g}, alpha0 {s['alpha0']:g} deg)")

    # --- motion, forces -------------------------------------------------------------------------
    def _move(self, q: NDArray, qdot: NDArray) -> None:
        """Place the grid at the structural state ``(q, q')`` (module notes)."""
        ks = self._run["ks"]
        q = np.asarray(q, dtype=float)
        qdot = np.asarray(qdot, dtype=float)
        if q.shape != (2,) or qdot.shape != (2,):
            raise BenchsuiteError(f"euler2d: expects q = [h/b, alpha] (2 dof), got shape {q.shape}")
        self.mg.set_motion(-q[1], -2.0 * qdot[1] / ks, (0.0, -qdot[0] / ks), self.x_ea)

    def coefficients(self) -> dict[str, float]:
        """``cl``, ``cd`` and ``cm`` (nose-up, about the elastic axis) of the current flow."""
        Fx, Fy, Mz = self.kernels.wall_forces()
        a = self.alpha0
        q_inf = 0.5
        return dict(cl=float((-Fx * math.sin(a) + Fy * math.cos(a)) / q_inf),
                    cd=float((Fx * math.cos(a) + Fy * math.sin(a)) / q_inf),
                    cm=float(-Mz / q_inf))

    def generalized_forces(self) -> NDArray:
        c = self.coefficients()
        vs = self._run["vstar"]
        return (vs * vs / math.pi) * np.array([-c["cl"], 2.0 * c["cm"]])

    # --- one physical step ----------------------------------------------------------------------
    def _bdf_step(self, q: NDArray, qdot: NDArray) -> NDArray:
        s = self.settings
        k = self.kernels
        run = self._run
        # U^{n-1} <- U^n, U^n <- U; the source S^n and phi of (A/dt)(phi U - S^n) (fv.dual_time)
        bdf = bdf_step(int(s["time_order"]), run["steps"], run["have_prev"])
        c1, c2, c3, phi, trapezoidal = bdf.c1, bdf.c2, bdf.c3, bdf.phi, bdf.trapezoidal
        if trapezoidal:  # 2 (U - U^n) / dt + (R(U) + R(U^n)) / A: S^n = 2 U^n - dt R(U^n) / A
            k.residual()  # R(U^n) on the grid of t_n, before it moves
        # extrapolate through levels after the initial one (the start of a run is not smooth in time)
        order = max(0, min(int(s["extrapolation"]), run["steps"] - 1))
        k.new_step(c1, c2, c3, order)
        if trapezoidal:
            k.add_residual_to_source(-run["dt"])
        self.mg.restrict_source()
        self._move(q, qdot)
        k.copy(k.Ustart, k.U)
        while True:
            n_it, r, r0, status = self._pseudo_solve(phi, 1.0 / run["dt"])
            self.counters.pseudo_iterations += n_it
            if status == "converging":
                break
            if self.mg.active > 1:
                # the coarsest level stalls or blows up the cycle at this step: drop it for the rest
                # of the run and redo the step from its initial guess
                self.mg.active -= 1
                self.level_drops.append((run["steps"] + 1, self.mg.active, status))
                k.copy(k.U, k.Ustart)
                continue
            raise FlowDivergedError(
                f"euler2d: physical step {run['steps'] + 1} diverged in pseudo time (iteration {n_it}, "
                f"residual {r:.3e}, q = {np.asarray(q).round(6).tolist()})"
            )
        self.counters.fluid_solves += 1
        self.log_step(n_it, r, r0)
        run["have_prev"] = True
        run["steps"] += 1
        return self.generalized_forces()

    def _pseudo_solve(self, phi: float, inv_dt: float) -> tuple[int, float, float, str]:
        """Multigrid cycles of one physical step from the current ``U``: ``(cycles, residual, initial
        residual, status)``: ``"converging"`` (it reached ``pseudo_tol``, or the cap with the residual
        below its initial value), ``"stalled"`` (from cycle ``STALL_CYCLES`` on, the residual above
        its initial value or twice its minimum, while there is a coarse level to drop: a
        growing mode of the cycle) or ``"diverged"`` (non-finite, negative density or pressure, or
        up by 1e3)."""
        s = self.settings
        k = self.kernels
        cfl = s["cfl"]
        k.begin_pseudo(cfl)
        r0 = None
        r_min = math.inf
        n_it = 0
        r = 0.0
        for n_it in range(1, int(s["pseudo_max_iter"]) + 1):
            r = self.mg.cycle(cfl, phi, inv_dt, coarse_cfl=s["coarse_cfl"])
            if r0 is None:
                r0 = max(r, 1e-300)
            bad = self.mg.take_bad()  # always taken: a flag left set would fail the next run
            if bad or not math.isfinite(r) or r > 1e3 * r0:
                return n_it, r, r0, "diverged"
            r_min = min(r_min, r)
            if n_it >= STALL_CYCLES and (r > r0 or r > 2.0 * r_min) and self.mg.active > 1:
                return n_it, r, r0, "stalled"
            if r <= s["pseudo_tol"] * r0 and n_it > 1:
                break
        return n_it, r, r0, "converging"


@hookimpl
def benchsuite_flow_solvers():
    return [Euler2D]
