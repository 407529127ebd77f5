"""The interfaces between the framework and its plugins, and their small dataclasses.

A coupling scheme knows the structure and talks to the flow only through :class:`FlowSolver`;
a flow solver knows nothing of schemes; the harness knows both only by name (see
``benchsuite.plugins``).

Time is nondimensional throughout: ``tau = omega_ref * t`` with ``omega_ref`` the case's reference
frequency (the pitch frequency ``omega_alpha`` of a typical section).  Generalised forces ``F`` are in
the structure's nondimensional units, so that ``M q'' + G q' + K q = F``.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from benchsuite.errors import BenchsuiteError, SettingsError
from benchsuite.settings_spec import Setting, keyed_settings, resolve_settings, stored_settings

# ``Structure`` (benchsuite.structure) appears in annotations only, as a name: structure imports this
# module, never the other way round.

__all__ = [
    "BenchsuiteError",
    "Case",
    "CouplingScheme",
    "Counters",
    "FlowSolver",
    "RunSetup",
    "Setting",
    "SettingsError",
    "keyed_settings",
    "resolve_settings",
    "stored_settings",
]


@dataclass
class Counters:
    """Work done by a flow solver: fluid solves (physical steps), pseudo-iterations, seconds."""

    fluid_solves: int = 0
    pseudo_iterations: int = 0
    wall_time_s: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return {
            "fluid_solves": self.fluid_solves,
            "pseudo_iterations": self.pseudo_iterations,
            "fluid_wall_time_s": self.wall_time_s,
        }


@dataclass(frozen=True)
class Case:
    """A flutter case: a structure, a flow condition and the defaults of a run.

    Attributes
    ----------
    name : str
        Unique kebab-case name (``typical-section``).
    structure : dict
        Structural parameters; ``kind = "typical-section"`` (keys ``a``, ``x_alpha``, ``r_alpha2``,
        ``omega_ratio``, ``mu``) or ``kind = "modal"`` (``generalized_masses``, ``frequencies``,
        ``damping_ratios``, ``omega_ref``, ``mu``, ``semichord``, optional ``mode_shapes`` file).
    mach : float
        Default free-stream Mach number.
    default_solver : str
        Flow solver used when none is named.
    vstar : float
        Default flutter speed index ``V* = U / (b omega_alpha sqrt(mu))`` of a run.
    flutter_frequency : float or None
        Reference flutter frequency ``omega_f / omega_ref`` at ``mach`` for every solver; fixes
        ``dt = T_flutter / N``.  ``None``: the solver's ``references`` entry, else its linear reference.
    periods : float
        Default number of flutter periods of a run.
    n_per_period : int
        Default number of steps per flutter period N of a run.
    perturbation : dict
        Initial state: ``q0`` and ``qdot0`` lists (generalised coordinates and their rates).
    airfoil : str or None
        Section name for flow solvers that build a mesh.
    solver_settings : dict
        Per-solver default settings, ``{solver_name: {key: value}}``.
    references : dict
        Per-solver reference flutter points, ``{solver_name: {"flutter_speed_index": ..,
        "flutter_frequency": .., "source": ".."}}``, for solvers without an exact linear reference.
    published : dict
        What a publication reports for this case, printed beside benchsuite's own results (never
        used to compute them): ``{"source": "..", "stability_limits": {scheme: "as stated"}}``.
    source : str or None
        File the case came from.
    """

    name: str
    structure: dict
    mach: float
    default_solver: str
    vstar: float
    flutter_frequency: float | None = None
    periods: float = 20.0
    n_per_period: int = 100
    perturbation: dict = field(default_factory=dict)
    airfoil: str | None = None
    title: str = ""
    solver_settings: dict = field(default_factory=dict)
    references: dict = field(default_factory=dict)
    published: dict = field(default_factory=dict)
    source: str | None = None

    def reference(self, solver: str) -> dict:
        """The case file's reference flutter point for one flow solver (``[reference.<solver>]``), or ``{}``."""
        return dict(self.references.get(solver, {}))


@dataclass(frozen=True)
class RunSetup:
    """What a flow solver needs to start a run.

    ``dt`` is the physical (nondimensional) time step; ``vstar`` sets the dynamic pressure and the
    ratio ``U / (b omega_ref) = vstar * sqrt(mu)`` between the structure's time and the flow's.
    """

    case: Case
    structure: "Structure"
    vstar: float
    dt: float
    q0: NDArray
    qdot0: NDArray


class FlowSolver(ABC):
    """A flow solver driven as a CFD code is in loose coupling.

    Life cycle: ``prepare(case, mach)`` once per case and flow condition (mesh, steady state), then per
    run ``start(run)`` and repeated ``advance(q, qdot)``.  ``checkpoint``/``restore`` let a scheme redo
    a step (the predictor-corrector schemes do).
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    settings_spec: ClassVar[dict[str, Setting]] = {}

    def __init__(self, **settings: Any) -> None:
        self.settings = resolve_settings(f"flow solver {self.name!r}", self.settings_spec, settings)
        self.counters = Counters()

    # --- the interface -------------------------------------------------------------------
    @abstractmethod
    def prepare(self, case: Case, mach: float) -> None:
        """Build what depends only on the case and the flow condition (mesh, steady state)."""

    @abstractmethod
    def start(self, run: RunSetup) -> NDArray:
        """Set up a run at ``run.vstar`` with step ``run.dt``; return the forces ``F_0`` at ``(q0, qdot0)``."""

    @abstractmethod
    def advance(self, q: NDArray, qdot: NDArray) -> NDArray:
        """Advance the flow one physical step ``t_n -> t_n+1``.

        The boundary moves from the structural state last seen to ``(q, qdot)``; returns ``F_n+1``.
        """

    @abstractmethod
    def checkpoint(self) -> object:
        """An opaque token of the flow state at the current time level."""

    @abstractmethod
    def restore(self, token: object) -> None:
        """Return the flow to a state given by :meth:`checkpoint`."""

    # --- optional ------------------------------------------------------------------------
    def added_mass(self, case: Case, structure: "Structure", vstar: float) -> NDArray | None:
        """Generalised apparent-mass matrix to add to the structure's ``M`` (``None``: none).

        A flow solver whose forces contain an exact acceleration term may hand it to the structure,
        so that what it returns stays a function of position and velocity only.
        """
        return None

    def reference_flutter(self, case: Case, mach: float) -> tuple[float, float] | None:
        """The exact ``(vstar_f, omega_f / omega_ref)`` of this model, where it has one."""
        return None

    def monolithic_matrix(self, case: Case, structure: "Structure", vstar: float) -> NDArray | None:
        """The coupled continuous system ``X' = S X`` with ``X = [q, q', flow states]``, where linear."""
        return None

    def describe(self) -> str:
        return self.description

    @classmethod
    def planned_threads(cls, budget: int, settings: dict | None = None) -> int:
        """The threads a run of this solver with ``settings`` uses in a worker that may use ``budget``
        cores, as :meth:`threads` will report them: 1 for a solver that runs on the calling thread (a
        sweep's estimate compares stored runs on as many)."""
        return 1

    def threads(self) -> int:
        """The threads this solver's runs use in this process (kept with each run's timings)."""
        return 1

    def step_seconds(self) -> float | None:
        """Seconds one fluid solve (a physical step of a scheme that solves the flow once a step) takes
        with these settings, where the solver knows (a figure measured on its development machine, for
        a sweep's estimate before any unit is stored)."""
        return None

    # --- helpers for implementations -------------------------------------------------------
    def _timed(self):
        return _Timer(self.counters)


class _Timer:
    def __init__(self, counters: Counters) -> None:
        self.counters = counters

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.counters.wall_time_s += time.perf_counter() - self.t0
        return False


class CouplingScheme(ABC):
    """A loosely (or strongly) coupled time-marching scheme for ``E' = A E + B F``.

    Subclasses give the scheme's formula in :meth:`_step_impl`, which advances one step from the
    history ``self.E_hist[-1] = E_n, self.E_hist[-2] = E_n-1, ...`` (and ``F_hist`` alike; the
    newest-first arrays ``self.AEh[j] = A E_n-j``, ``self.BFh[j] = B F_n-j`` and
    ``self.fh[j] = f_n-j`` hold the same levels premultiplied, each computed once), calls the
    flow through ``self.flow`` and returns ``(E_n+1, F_n+1)``.  :meth:`step` does the bookkeeping and
    the start-up shared by every scheme (see :mod:`benchsuite.startup`).

    Class attributes
    ----------------
    order : int
        Nominal order of accuracy claimed by the scheme's source.
    fluid_solves_per_step : int or None
        Fluid advances per step (``None``: varies, the scheme counts them).
    history : int
        Number of past levels ``(E_k, F_k)`` the formula needs, the current one included.
    min_steps_per_period : int
        Smallest N per flutter period the harness accepts for this scheme.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    order: ClassVar[int]
    fluid_solves_per_step: ClassVar[int | None] = 1
    history: ClassVar[int] = 1
    min_steps_per_period: ClassVar[int] = 4
    family: ClassVar[str] = ""

    def __init__(self, A: NDArray, B: NDArray, flow: FlowSolver, dt: float, E0: NDArray, F0: NDArray) -> None:
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        self.flow = flow
        self.dt = float(dt)
        self.n_state = self.A.shape[0]
        self.n_dof = self.n_state // 2
        self.E_hist: list[NDArray] = []
        self.F_hist: list[NDArray] = []
        # newest-first arrays of A E_k, B F_k and f_k = A E_k + B F_k over the history
        depth = max(self.history, 1)
        self.AEh = np.zeros((depth, self.n_state))
        self.BFh = np.zeros((depth, self.n_state))
        self.fh = np.zeros((depth, self.n_state))
        self._push(np.asarray(E0, dtype=float).copy(), np.asarray(F0, dtype=float).copy())
        self.step_index = 0
        self.startup_steps = 0
        self.startup_fluid_solves = 0
        self._pending: list[tuple[NDArray, NDArray]] = []
        self._init()

    def _init(self) -> None:
        """Per-scheme precomputation (matrices that depend only on A, B and dt)."""

    # -- state ---------------------------------------------------------------------------
    @property
    def E(self) -> NDArray:
        return self.E_hist[-1]

    @property
    def F(self) -> NDArray:
        return self.F_hist[-1]

    @property
    def t(self) -> float:
        return self.step_index * self.dt

    def f(self, E: NDArray, F: NDArray) -> NDArray:
        """The state derivative ``f = A E + B F``."""
        return self.A @ E + self.B @ F

    def advance_flow(self, E: NDArray) -> NDArray:
        """One fluid advance to the structural state ``E = [q, q']``; returns the forces there."""
        n = self.n_dof
        return np.asarray(self.flow.advance(E[:n], E[n:]), dtype=float)

    # -- stepping ------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one step ``t_n -> t_n+1``: start-up while history is short, else the formula."""
        if len(self.E_hist) < self.history and not self._pending:
            from benchsuite.startup import startup_block

            block = startup_block(self, self.history - len(self.E_hist))
            self._pending = list(block)
            self.startup_steps = len(block)
        if self._pending:
            E_new, F_new = self._pending.pop(0)
        else:
            E_new, F_new = self._step_impl()
        self._push(E_new, F_new)
        self.step_index += 1

    def _push(self, E: NDArray, F: NDArray) -> None:
        """Append level ``(E, F)`` to the history, dropping levels the formula no longer needs."""
        self.E_hist.append(E)
        self.F_hist.append(F)
        keep = max(self.history, 1)
        if len(self.E_hist) > keep:
            del self.E_hist[:-keep]
            del self.F_hist[:-keep]
        if keep > 1:
            self.AEh[1:] = self.AEh[:-1]
            self.BFh[1:] = self.BFh[:-1]
            self.fh[1:] = self.fh[:-1]
        self.AEh[0] = self.A @ E
        self.BFh[0] = self.B @ F
        self.fh[0] = self.AEh[0] + self.BFh[0]

    @abstractmethod
    def _step_impl(self) -> tuple[NDArray, NDArray]:
        """The scheme's formula: return ``(E_n+1, F_n+1)``; one comment per equation."""

    def seed_history(self, E_past: list[NDArray], F_past: list[NDArray]) -> None:
        """Replace the history by given levels (oldest first, the current one last).

        The flow solver must already be at the last level.  Used by tests that start a multi-step
        scheme from an exact solution.
        """
        self.E_hist, self.F_hist = [], []
        for e, f in zip(E_past, F_past):
            self._push(np.asarray(e, dtype=float).copy(), np.asarray(f, dtype=float).copy())
