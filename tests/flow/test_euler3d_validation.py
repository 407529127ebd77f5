"""euler3d against references computed independently of its code: the 2D solver on a slab, and
lifting-surface theory for the wing's lift slope.  Slow (minutes each on the 2-core machine)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def _slab(points: np.ndarray, nk: int = 4, width: float = 0.05) -> np.ndarray:
    """The 2D O-grid ``points`` (``(ni, nj + 1, 2)``, x and z) extruded in ``y`` over ``nk`` cells, its
    ``i`` order reversed where that is what makes the cells right-handed (positive volumes)."""
    from benchsuite_plugins.flow.euler3d.quality import cell_volumes

    X = _extrude(points, nk, width)
    if cell_volumes(X).min() > 0.0:
        return X
    return _extrude(np.concatenate([points[:1], points[:0:-1]], axis=0), nk, width)


def _extrude(points, nk, width):
    ni, nj1 = points.shape[:2]
    X = np.empty((ni + 1, nj1, nk + 1, 3))
    closed = np.concatenate([points, points[:1]], axis=0)
    X[..., 0] = closed[:, :, None, 0]
    X[..., 2] = closed[:, :, None, 1]
    X[..., 1] = np.linspace(0.0, width * nk, nk + 1)[None, None, :]
    return X


def test_a_slab_between_two_symmetry_planes_is_the_2d_solver_s_section():
    """NACA 0012 at M 0.8 and 1.25 deg (AGARD-AR-211 case 01) on euler2d's coarse O-grid extruded
    into a slab of four cells between two symmetry planes: the 3D kernels' flow is two-dimensional
    and its lift and drag are euler2d's, an independent implementation of the same JST scheme.
    Measured at eed5b18+: cl 0.347955 against 0.347961 (-1.6e-5 relative), cd 0.0223204 against
    0.0223219; the issue asks for 1 %."""
    from benchsuite_plugins.flow.euler2d.mesh import make_mesh as mesh2d
    from benchsuite_plugins.flow.euler2d.solver import Euler2D
    from benchsuite_plugins.flow.euler3d.kernels import Euler3DKernels
    from benchsuite_plugins.flow.euler3d.quality import cell_volumes, face_vectors
    from benchsuite_plugins.flow.fv.driver import steady_iterations

    alpha = math.radians(1.25)
    flat = Euler2D(alpha0=1.25, steady_cache=False)
    flat.setup_section("naca0012", 0.8)
    ref = flat.steady_info

    X = _slab(mesh2d("naca0012", "coarse").points)
    assert cell_volumes(X).min() > 0.0
    nk = X.shape[2] - 1
    k = Euler3DKernels(X, nk, top_symmetry=True)
    W = k.set_freestream(0.8, alpha)
    steady_iterations(k, W, 3.5, 1e-6, 40000, "slab")
    k.primitives(0, 0.0)
    p = k.W.to_numpy()[:, 0, :, 3]
    assert np.ptp(p, axis=1).max() < 1e-9 * np.abs(p).max()          # the same section at every k
    Sj = face_vectors(X[:, :2])[1][:, 0]
    Fx, Fy, Fz = (-(p - W[4])[..., None] * Sj).sum(axis=(0, 1))
    q_span = 0.5 * (X[0, 0, -1, 1] - X[0, 0, 0, 1])
    cl = (-Fx * math.sin(alpha) + Fz * math.cos(alpha)) / q_span
    cd = (Fx * math.cos(alpha) + Fz * math.sin(alpha)) / q_span
    assert Fy == 0.0
    assert cl == pytest.approx(ref["cl"], rel=1e-3)
    assert cd == pytest.approx(ref["cd"], rel=1e-3)


def test_lift_slope_of_the_wing_at_mach_0_5_is_lifting_surface_theory_s(registry):
    """The AGARD 445.6 wing at M 0.5 and 1 deg on the coarse mesh against the DATCOM / Helmbold-
    Diederich lifting-surface formula (USAF DATCOM sec. 4.1.3.2; Polhamus 1949), computed here from
    the planform alone:

        CL_alpha = 2 pi A / (2 + sqrt(A^2 beta^2 (1 + tan^2 L_c/2 / beta^2) + 4)),

    A = (2 b)^2 / (2 S_half) = 3.287, tan L_c/2 = 1 - (c_r - c_t) / (4 b) = 0.9376 (45 deg at the
    quarter chord), beta^2 = 1 - M^2: 3.107 per radian, cl = 0.0542 at 1 deg.  The formula is good
    to a few per cent for thin wings in subsonic flow; the coarse mesh's dissipation costs some
    lift.  A wrong reference area, a lost factor or a wrong sign fails it by far more than 10 %."""
    case = registry.case("agard445.6")
    sol = registry.solver("euler3d")(alpha0=1.0)
    sol.prepare(case, 0.5)
    cr, ct, b = 0.5587, 0.3686, 0.762
    A = (2 * b) ** 2 / (b * (cr + ct))
    tan_half = 1.0 - (cr - ct) / (4 * b)
    beta2 = 1.0 - 0.5**2
    cla = 2 * math.pi * A / (2 + math.sqrt(A * A * beta2 * (1 + tan_half**2 / beta2) + 4))
    expected = cla * math.radians(1.0)
    cl = sol.steady_info["cl"]
    print(f"lift at M 0.5, 1 deg: cl {cl:.5f} against lifting-surface theory {expected:.5f} "
          f"({cl / expected - 1:+.2%})")
    assert cl == pytest.approx(expected, rel=0.10)
