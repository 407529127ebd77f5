"""One run: case + flow solver + coupling scheme at one ``V*`` and one N per flutter period.

``dt = T_flutter / N`` with ``T_flutter = 2 pi / omega_f`` the case's reference flutter period at its
Mach number (the case file's ``flutter_frequency``, else the flow solver's own linear reference), so
that one N means one time step for every scheme and every ``V*`` of a sweep.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from benchsuite.api import BenchsuiteError, Case, FlowSolver, RunSetup
from benchsuite.plugins import Registry, default_registry
from benchsuite.resume import RunCheckpoint
from benchsuite.structure import Structure, initial_state, structure_from_case

DIVERGENCE_FACTOR = 1.0e4
#: A run may take at most this share of the machine's memory for its time history.
MEMORY_SHARE = 0.5


def history_bytes(n_steps: int, n_dof: int) -> int:
    """Bytes of a run's time history: ``t``, ``E = [q, q']`` and ``F`` in float64 at every step, and
    the response's copies of them (``q``, ``q'``, ``F`` slices): twice the arrays."""
    return 2 * 8 * (int(n_steps) + 1) * (1 + 3 * int(n_dof))


def physical_memory() -> int | None:
    """The machine's physical memory in bytes, where the OS tells."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def check_history_memory(n_steps: int, n_dof: int) -> None:
    """A :class:`BenchsuiteError` with the estimate, before anything is allocated, where a run's time
    history would take more than ``MEMORY_SHARE`` of the machine's memory."""
    need, have = history_bytes(n_steps, n_dof), physical_memory()
    if have is not None and need > MEMORY_SHARE * have:
        raise BenchsuiteError(
            f"a run of {n_steps} steps would need about {need / 2**30:.3g} GiB for its time history, more than "
            f"{MEMORY_SHARE:.0%} of this machine's {have / 2**30:.3g} GiB: fewer --periods or a smaller --n-per-period")


def resolve_case(case: Case | str | Path, registry: Registry | None = None) -> Case:
    """A :class:`Case` from a case object, a registered name or the path of a case TOML file."""
    if isinstance(case, Case):
        return case
    text = str(case)
    registry = registry or default_registry()
    if text.endswith(".toml") or Path(text).is_file():
        return registry.case_from_file(text)
    return registry.case(text)


def make_solver(case: Case, solver: str | FlowSolver | None = None, settings: dict | None = None,
                registry: Registry | None = None, mach: float | None = None) -> FlowSolver:
    """A prepared flow solver: the case's default unless named, with the case's and the given settings."""
    if isinstance(solver, FlowSolver):
        return solver
    registry = registry or default_registry()
    name = solver or case.default_solver
    cls = registry.solver(name)
    merged = {**case.solver_settings.get(name, {}), **(settings or {})}
    inst = cls(**merged)
    inst.prepare(case, case.mach if mach is None else mach)
    return inst


def reference_flutter(case: Case, flow: FlowSolver) -> tuple[float | None, float | None, str]:
    """``(vstar_f, omega_f, source)``: the reference flutter point of this case for this solver.

    Precedence: the case file's ``[reference.<solver>]`` table, else the solver's own exact linear
    reference; ``(None, None, "")`` if neither exists.
    """
    ref = case.reference(flow.name)
    if "flutter_frequency" in ref or "flutter_speed_index" in ref:
        return ref.get("flutter_speed_index"), ref.get("flutter_frequency"), ref.get("source", f"{case.source}")
    exact = flow.reference_flutter(case, case.mach)
    if exact is not None:
        return float(exact[0]), float(exact[1]), f"{flow.name} exact linear reference"
    return None, None, ""


def flutter_frequency(case: Case, flow: FlowSolver) -> float:
    """``omega_f / omega_ref`` fixing ``T_flutter``.

    The case's ``flutter_frequency`` if set (one for all solvers), else :func:`reference_flutter`.
    """
    if case.flutter_frequency is not None:
        return float(case.flutter_frequency)
    wf = reference_flutter(case, flow)[1]
    if wf is None:
        raise BenchsuiteError(
            f"case {case.name!r} gives no flutter frequency for flow solver {flow.name!r} and the solver has "
            f"no linear reference: add [reference.{flow.name}] flutter_frequency = ... to the case file"
        )
    return float(wf)


def time_step(case: Case, flow: FlowSolver, n_per_period: int) -> float:
    """``dt = T_flutter / N``."""
    return 2.0 * math.pi / flutter_frequency(case, flow) / float(n_per_period)


@dataclass
class Response:
    """The time history of one run and what it cost."""

    case: str
    solver: str
    scheme: str
    vstar: float
    n_per_period: int
    dt: float
    periods: float
    t: NDArray
    q: NDArray
    qdot: NDArray
    F: NDArray
    status: str                  # "ok" or "diverged"
    reason: str = ""
    fluid_solves: int = 0
    startup_fluid_solves: int = 0
    pseudo_iterations: int = 0
    wall_time_s: float = 0.0
    fluid_wall_time_s: float = 0.0
    threads: int = 1             # the flow solver's threads (FlowSolver.threads)
    dof_names: tuple = ()
    extra: dict = field(default_factory=dict)
    #: the identification's channel weights (:func:`benchsuite.analysis.growth_rate`): for a modal
    #: structure the square roots of its generalised stiffnesses, else ``None`` (each coordinate by its RMS)
    channel_weights: tuple | None = None

    @property
    def period(self) -> float:
        return self.dt * self.n_per_period

    def identify(self, last_periods: float | None = None):
        """Growth rate and frequency of the dominant response over the last periods (matrix pencil)."""
        from benchsuite.analysis import growth_rate

        span = self.t[-1] - self.t[0]
        if last_periods is None:
            last_periods = max(min(0.5 * span / self.period, 10.0), 1.0)
        return growth_rate(self.t, self.q, last_periods=last_periods, period=self.period,
                           weights=self.channel_weights)

    def to_frame(self):
        import pandas as pd

        cols: dict[str, Any] = {"t": self.t}
        names = self.dof_names or tuple(f"q{i + 1}" for i in range(self.q.shape[1]))
        for i, nm in enumerate(names):
            cols[nm] = self.q[:, i]
        for i, nm in enumerate(names):
            cols[f"d({nm})/dt"] = self.qdot[:, i]
        for i, nm in enumerate(names):
            cols[f"F[{nm}]"] = self.F[:, i]
        return pd.DataFrame(cols)

    def summary(self) -> dict:
        return {
            "case": self.case, "solver": self.solver, "scheme": self.scheme,
            "n_per_period": self.n_per_period, "vstar": self.vstar, "dt": self.dt, "periods": self.periods,
            "status": self.status, "reason": self.reason, "steps": len(self.t) - 1,
            "fluid_solves": self.fluid_solves, "startup_fluid_solves": self.startup_fluid_solves,
            "pseudo_iterations": self.pseudo_iterations, "wall_time_s": self.wall_time_s,
            "fluid_wall_time_s": self.fluid_wall_time_s, "threads": self.threads,
        }


def build_scheme(scheme_cls, structure: Structure, flow: FlowSolver, vstar: float, dt: float,
                 q0: NDArray, qdot0: NDArray, case: Case):
    """Start the flow at ``(q0, qdot0)`` and build the scheme on the structure it sees.

    Returns ``(scheme, structure_used)``; ``structure_used`` includes any apparent mass the flow
    solver hands to the structure.
    """
    used = structure.with_added_mass(flow.added_mass(case, structure, vstar))
    F0 = flow.start(RunSetup(case=case, structure=structure, vstar=vstar, dt=dt, q0=q0, qdot0=qdot0))
    A, B = used.state_space()
    E0 = np.concatenate([q0, qdot0])
    return scheme_cls(A, B, flow, dt, E0, F0), used


def simulate(case: Case | str, solver: str | FlowSolver | None = None, scheme: str | type = "hlm4",
             vstar: float | None = None, n_per_period: int = 100, periods: float | None = None,
             q0=None, qdot0=None, *, solver_settings: dict | None = None, registry: Registry | None = None,
             divergence_factor: float = DIVERGENCE_FACTOR,
             progress: Callable[[int, int], None] | None = None,
             on_step: Callable[[int, int, NDArray, Any], None] | None = None,
             checkpoint: RunCheckpoint | None = None) -> Response:
    """Run one coupled simulation; a run that blows up stops early with status ``diverged``.

    Parameters
    ----------
    case : Case or str
        A case, a registered case name or a case TOML path.
    solver : str or FlowSolver, optional
        Flow solver name (default: the case's) or a prepared instance (reused across runs).
    scheme : str or CouplingScheme subclass
        Coupling scheme.
    vstar, periods : float, optional
        Flutter speed index and number of flutter periods (defaults from the case).
    n_per_period : int
        Steps per reference flutter period, ``dt = T_flutter / N``.
    q0, qdot0 : array_like, optional
        Initial generalised coordinates and rates (default: the case's perturbation).
    divergence_factor : float
        The run is ``diverged`` once ``max |E|`` exceeds this multiple of ``max |E_0|`` (or is not finite).
    progress : callable, optional
        ``progress(step, total)`` called every 1 % of the steps.
    on_step : callable, optional
        ``on_step(step, total, E, counters)`` at the same steps, with the structural state
        ``E = [q, q']`` and the flow's counters (fluid solves, pseudo-iterations) so far.
    checkpoint : RunCheckpoint, optional
        Where the run saves its state every few minutes and, where a save of the same run exists,
        goes on from it (:mod:`benchsuite.resume`); the response is the uninterrupted run's, its
        work and times those of every part (``extra["resumed_at_step"]``: where this part began).
        A holding checkpoint keeps the run's result at its end, for the caller to clear once stored.
    """
    registry = registry or default_registry()
    case = resolve_case(case, registry)
    scheme_cls = registry.scheme(scheme) if isinstance(scheme, str) else scheme
    vstar = case.vstar if vstar is None else float(vstar)
    periods = case.periods if periods is None else float(periods)
    n_per_period = int(n_per_period)
    if not (vstar > 0 and periods > 0 and math.isfinite(vstar) and math.isfinite(periods)):
        raise BenchsuiteError(f"V* and periods must be positive and finite (got V* = {vstar}, periods = {periods})")
    if n_per_period < scheme_cls.min_steps_per_period:
        raise BenchsuiteError(
            f"N = {n_per_period} is below scheme {scheme_cls.name!r}'s minimum of {scheme_cls.min_steps_per_period} steps per period"
        )
    structure = structure_from_case(case)
    check_history_memory(int(round(periods * n_per_period)), structure.n_dof)
    flow = make_solver(case, solver, solver_settings, registry)
    cq0, cqd0 = initial_state(case)
    q0 = cq0 if q0 is None else np.asarray(q0, float)
    qdot0 = cqd0 if qdot0 is None else np.asarray(qdot0, float)
    dt = time_step(case, flow, n_per_period)
    nsteps = int(round(periods * n_per_period))
    n = structure.n_dof

    c0 = _work(flow)
    wall0 = time.perf_counter()
    status, reason = "ok", ""
    t = np.arange(nsteps + 1) * dt
    E = np.full((nsteps + 1, 2 * n), np.nan)
    F = np.full((nsteps + 1, n), np.nan)
    try:
        sch, _ = build_scheme(scheme_cls, structure, flow, vstar, dt, q0, qdot0, case)
    except BenchsuiteError as exc:
        raise BenchsuiteError(f"{flow.name}: could not start the run: {exc}") from None
    E[0], F[0] = sch.E, sch.F
    limit = divergence_factor * max(float(np.max(np.abs(E[0]))), 1e-300)
    last = nsteps
    every = max(nsteps // 100, 1)
    before = checkpoint.resume(flow, sch, E, F) if checkpoint is not None else None
    if before is not None:                    # the work of the earlier parts counts as this run's
        c0 = tuple(now - done for now, done in zip(_work(flow), before["counters"]))
    cpu0 = time.process_time()
    start = 1 if before is None else before["step"] + 1
    ended = before is not None and "ended" in before
    if ended:                                 # it ended before its result was stored: no step to take
        status, reason, last = before["ended"][0], before["ended"][1], int(before["ended"][2])
        start = nsteps + 1
    for k in range(start, nsteps + 1):
        try:
            sch.step()
        except BenchsuiteError as exc:       # a flow solver that fails (negative pressure, no convergence)
            status, reason, last = "diverged", f"step {k}: {exc}", k - 1
            break
        e = sch.E
        E[k], F[k] = e, sch.F
        amp = float(np.max(np.abs(e)))
        if not math.isfinite(amp) or amp > limit:
            status, last = "diverged", (k if math.isfinite(amp) else k - 1)
            reason = f"step {k}: max|E| = {amp:.3g} > {divergence_factor:g} x initial" if math.isfinite(amp) else f"step {k}: non-finite state"
            break
        if k % every == 0:
            if progress is not None:
                progress(k, nsteps)
            if on_step is not None:
                on_step(k, nsteps, e, flow.counters)
        if checkpoint is not None and k < nsteps and checkpoint.due(k):
            earlier = (0.0, 0.0) if before is None else (before["wall"], before["cpu"])
            checkpoint.save_run(k, flow, sch, E, F, tuple(a - b for a, b in zip(_work(flow), c0)),
                                time.perf_counter() - wall0 + earlier[0], time.process_time() - cpu0 + earlier[1])
    wall = time.perf_counter() - wall0 + (0.0 if before is None else before["wall"])
    c1 = _work(flow)
    if checkpoint is not None and not (ended and checkpoint.hold):   # a held result stays as it was saved
        checkpoint.save_end(last, sch, E, F, tuple(a - b for a, b in zip(c1, c0)), wall,
                            time.process_time() - cpu0 + (0.0 if before is None else before["cpu"]), status, reason)
    sl = slice(0, last + 1)
    return Response(
        case=case.name, solver=flow.name, scheme=scheme_cls.name, vstar=vstar, n_per_period=n_per_period,
        dt=dt, periods=periods, t=t[sl], q=E[sl, :n], qdot=E[sl, n:], F=F[sl], status=status, reason=reason,
        fluid_solves=c1[0] - c0[0], startup_fluid_solves=sch.startup_fluid_solves,
        pseudo_iterations=c1[1] - c0[1], wall_time_s=wall, fluid_wall_time_s=c1[2] - c0[2],
        threads=int(flow.threads()), dof_names=structure.dof_names, channel_weights=channel_weights(structure),
        extra={} if before is None else {"resumed_at_step": int(before["step"]), "earlier_wall_s": float(before["wall"]),
                                         "earlier_cpu_s": float(before["cpu"]), "saved_at_commit": before.get("commit")},
    )


def _work(flow: FlowSolver) -> tuple:
    """The flow solver's work counters: fluid solves, pseudo-iterations, fluid seconds."""
    return (flow.counters.fluid_solves, flow.counters.pseudo_iterations, flow.counters.wall_time_s)


def channel_weights(structure: Structure) -> tuple | None:
    """How a response's coordinates are weighed in its identification: a modal structure's by the
    square roots of its generalised stiffnesses (one norm, the strain energy), any other's ``None``
    (each by its RMS: a section's plunge and pitch have different units)."""
    if structure.kind != "modal":
        return None
    return tuple(float(np.sqrt(k)) for k in np.diag(structure.K))
