"""The moving mesh of ``euler2d`` against what the motion must give, computed independently.

The free-stream and closure checks cannot see a wrong grid velocity (any rigid velocity field closes
every cell, and a rigid motion changes no area), so these checks compute what the motion implies
without the kernels' formula:

* the face velocities against the time derivative, by central differences, of the face positions
  that the module notes of :mod:`benchsuite_plugins.flow.euler2d.solver` prescribe for ``(q, q')``
  (the grid turns by ``theta = -alpha`` about the elastic axis and translates by ``-h``);
* Galilean invariance: a section translating at constant velocity ``(0, -w)`` through a free stream
  ``(1, 0)`` sees exactly the flow of the section at rest in the stream ``(1, w)``.  The discrete ALE
  equations are Galilean-covariant (the conserved variables of the two frames are a constant linear
  map of each other, and the JST sensor, spectral radii, wall and far-field fluxes depend only on
  relative velocities), so every pseudo-iteration of the two problems agrees to round-off, and so do
  the wall pressure forces;
* a short forced pitching-plunging run pinned against its own stored generalised forces (a
  regression pin, computed at the commit named there: it guards the whole step, and says so).

Each was seen to fail with the plunge velocity dropped from ``EulerKernels.set_motion`` and with the
sign of its rotation term flipped (see the note of the commit that added this file).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchsuite.api import Case, RunSetup
from benchsuite.structure import typical_section
from benchsuite_plugins.flow.euler2d import mesh as meshmod
from benchsuite_plugins.flow.euler2d.physics import GAMMA
from benchsuite_plugins.flow.euler2d.solver import Euler2D

MACH = 0.8


def _rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@pytest.fixture(scope="module")
def coarse_solver():
    s = Euler2D(steady_cache=False, multigrid=1)
    s._setup(meshmod.make_mesh("naca0012", "coarse"), MACH)
    return s


@pytest.mark.parametrize("q, qdot", [((0.0, 0.0), (0.3, 0.0)),       # plunge only
                                     ((0.0, 0.0), (0.0, 0.5)),       # pitch rate only
                                     ((0.2, 0.15), (-0.4, 0.7))])    # both, displaced
def test_face_velocities_are_the_time_derivative_of_the_face_positions(coarse_solver, q, qdot):
    """``V = (dx/dt_f) . S`` on every face, with ``x(tau)`` the rigid placement of the face midpoint
    for ``q + tau q'`` differentiated numerically (``t_f = k_s tau / 2``, lengths in chords, ``h`` in
    semichords: a translation of ``-h / 2`` chords)."""
    s = coarse_solver
    ks = 0.81 * math.sqrt(60.0)
    s.x_ea = 0.5 * (1.0 + (-0.5))
    s._run = dict(ks=ks)
    q, qdot = np.array(q), np.array(qdot)
    s._move(q, qdot)
    k = s.kernels
    g = s.mesh.geometry()
    xea = np.array([s.x_ea, 0.0])

    def placed(points: np.ndarray, tau: float) -> np.ndarray:
        h, alpha = q + tau * qdot
        return (points - xea) @ _rotation(-alpha).T + xea + np.array([0.0, -0.5 * h])

    d = 1e-6
    for X, Sb, V in ((g["Xi"], g["Si"], k.Vi.to_numpy()), (g["Xj"], g["Sj"], k.Vj.to_numpy())):
        velocity = (placed(X, d) - placed(X, -d)) / (2 * d) * (2.0 / ks)     # d x / d t_f
        S = Sb @ _rotation(-q[1]).T
        expected = np.sum(velocity * S, axis=-1)
        scale = np.max(np.abs(expected))
        assert scale > 0
        assert np.max(np.abs(V - expected)) < 1e-7 * scale


def _galilean_pair(w: float, iterations: int = 250):
    """Wall forces after ``iterations`` steady pseudo-iterations of the translating section and of
    the section at rest in the relative stream, from the corresponding uniform states."""
    out = []
    p_inf = 1.0 / (GAMMA * MACH**2)
    for moving in (True, False):
        s = Euler2D(steady_cache=False, multigrid=1)
        s._setup(meshmod.make_mesh("naca0012", "coarse"), MACH)
        k = s.kernels
        if moving:
            k.Winf[None] = [1.0, 1.0, 0.0, p_inf]
            s.mg.set_motion(0.0, 0.0, (0.0, -w), s.x_ea)
            k.fill(1.0, 1.0, 0.0, p_inf)
        else:
            k.Winf[None] = [1.0, 1.0, w, p_inf]
            k.fill(1.0, 1.0, w, p_inf)
        k.set_smoothing(0.8, 0.8)
        k.take_bad()
        k.begin_pseudo(2.5)
        for _ in range(iterations):
            k.pseudo_iteration(2.5)
        assert not k.take_bad()
        k.primitives(0, 0.0)
        out.append((k.wall_forces(), k.U.to_numpy()[..., 0], k.W.to_numpy()))
    return out


def test_a_translating_section_sees_the_flow_of_the_section_at_rest_in_the_relative_stream():
    """Galilean invariance of the discrete ALE equations (module notes): plunging down at
    ``w = tan 2 deg`` through ``(1, 0)`` is the section at rest in ``(1, w)``, iteration by iteration:
    the wall forces, and the pressure and density fields, agree to round-off, and the relative
    velocities differ by the grid's velocity exactly."""
    w = math.tan(math.radians(2.0))
    (F_move, rho_move, W_move), (F_rest, rho_rest, W_rest) = _galilean_pair(w)
    assert abs(F_rest[1]) > 1e-3                          # the relative stream lifts the section
    assert np.max(np.abs(W_rest[..., 2] - W_rest[0, -1, 2])) > 1e-2   # and the flow is far from uniform
    np.testing.assert_allclose(F_move, F_rest, rtol=0, atol=1e-10 * np.max(np.abs(F_rest)))
    # W = (u, v, p, a): pressure, sound speed and density alike, the velocities offset by the grid's (0, -w)
    np.testing.assert_allclose(rho_move, rho_rest, rtol=0, atol=1e-10)
    np.testing.assert_allclose(W_move[..., 2:], W_rest[..., 2:], rtol=0, atol=1e-10)
    np.testing.assert_allclose(W_move[..., 0], W_rest[..., 0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(W_move[..., 1] + w, W_rest[..., 1], rtol=0, atol=1e-10)


# A regression pin, not an independent value: the generalised forces of steps 1-6 of the run below,
# as computed by this code at 7788a25 (the commit before this file's) (they guard the whole dual-time step:
# motion, fluxes, multigrid, forces; a deliberate change of the discretisation re-pins them).
PINNED_FORCES = [[-0.016904290808181968, -0.03225944041477137], [-0.01895919400698494, -0.033685435938369965],
                 [-0.021878957781697794, -0.03750345992142853], [-0.024762176404433085, -0.04185072331286965],
                 [-0.027063103238302924, -0.0453488917137064], [-0.02862599653545353, -0.04755957485582492]]


def test_short_forced_pitching_plunging_run_against_its_pinned_forces():
    case = Case(name="pin", structure=dict(kind="typical-section", a=-2.0, x_alpha=1.8, r_alpha2=3.48,
                                           omega_ratio=1.0, mu=60.0),
                mach=MACH, default_solver="euler2d", vstar=0.81, airfoil="naca64a010")
    s = Euler2D(steady_drop=1e-3, steady_cache=False, pseudo_max_iter=30)
    s.prepare(case, MACH)
    st = typical_section(a=-2.0, x_alpha=1.8, r_alpha2=3.48, omega_ratio=1.0, mu=60.0)
    dt = 2 * math.pi / 0.979 / 40
    s.start(RunSetup(case=case, structure=st, vstar=0.81, dt=dt, q0=np.zeros(2), qdot0=np.zeros(2)))
    F = []
    for n in range(1, 7):
        tau = n * dt
        w = 0.979
        q = np.array([0.02 * math.sin(w * tau), math.radians(1.0) * math.sin(w * tau + 0.5)])
        qd = np.array([0.02 * w * math.cos(w * tau), math.radians(1.0) * w * math.cos(w * tau + 0.5)])
        F.append(s.advance(q, qd))
    F = np.array(F)
    print(repr(F.tolist()))
    np.testing.assert_allclose(F, np.array(PINNED_FORCES), rtol=1e-9, atol=1e-12)
