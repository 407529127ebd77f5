"""Small O-H test grids for the ``euler3d`` kernels (the real generator is ``euler3d.mesh``, issue 16).

An unswept wing of unit chord with elliptic sections whose thickness ``t (1 - (y/b)^2)^{1/2}`` closes
at the tip ``y = b`` (node layer ``k_tip``); past it the sections are the zero-thickness sheet whose
upper node ``i`` is the lower node ``ni - i`` (the cut).  Each section's nodes go on straight rays
from the wall to a far-field circle of radius ``R`` about mid-chord, geometrically stretched; ``i``
runs from the trailing edge over the upper surface (right-handed with ``y`` spanwise).  The span
goes on uniformly to the tip and stretched beyond it to ``y = B``.
"""

from __future__ import annotations

import numpy as np


def wing_grid(ni=24, nj=10, nk=10, k_tip=6, thickness=0.12, b=1.0, B=4.0, R=5.0, stretch=1.35, prism=False):
    """Nodes ``(ni + 1, nj + 1, nk + 1, 3)`` and ``k_tip`` of the test wing (module notes); with ``prism``
    the section is the same at every ``k`` from ``y = 0`` to ``B`` (no tip, no cut: ``k_tip = nk``)."""
    assert ni % 2 == 0 and 0 < k_tip <= nk
    if prism:
        k_tip = nk
        y = np.linspace(0.0, B, nk + 1)
        h = np.full(nk + 1, 0.5 * thickness)
    else:
        y = np.concatenate([np.linspace(0.0, b, k_tip + 1),
                            b + (B - b) * (np.geomspace(1.0, 8.0, nk - k_tip + 1)[1:] - 1.0) / 7.0])
        h = 0.5 * thickness * np.sqrt(np.clip(1.0 - (y / b) ** 2, 0.0, None))
        h[k_tip:] = 0.0
    th = 2.0 * np.pi * np.arange(ni // 2 + 1) / ni
    xw = np.empty(ni + 1)
    sw = np.empty(ni + 1)  # sin(theta), upper half, mirrored exactly for the lower
    xw[: ni // 2 + 1] = 0.5 + 0.5 * np.cos(th)
    sw[: ni // 2 + 1] = np.sin(th)
    xw[ni // 2:] = xw[ni // 2::-1]
    sw[ni // 2:] = -sw[ni // 2::-1]
    s = (stretch ** np.arange(nj + 1) - 1.0) / (stretch**nj - 1.0)
    X = np.empty((ni + 1, nj + 1, nk + 1, 3))
    wall_x = xw[:, None]
    wall_z = sw[:, None] * h[None, :]
    far_x = 0.5 + R * np.cos(2.0 * np.pi * np.arange(ni + 1) / ni)
    far_z = R * np.sin(2.0 * np.pi * np.arange(ni + 1) / ni)
    far_x[-1], far_z[-1] = far_x[0], far_z[0]
    far_x[ni // 2:] = far_x[ni // 2::-1]
    far_z[ni // 2:] = -far_z[ni // 2::-1]
    X[..., 0] = (1 - s)[None, :, None] * wall_x[:, None, :] + s[None, :, None] * far_x[:, None, None]
    X[..., 1] = y[None, None, :]
    X[..., 2] = (1 - s)[None, :, None] * wall_z[:, None, :] + s[None, :, None] * far_z[:, None, None]
    return X, k_tip


def enforce_topology(X, k_tip):
    """Restore what perturbations must keep: the periodic seam, the coincident nodes of the cut sheet
    (and of the closed tip's node layer), and the symmetry plane ``y = 0``."""
    X = X.copy()
    ni = X.shape[0] - 1
    X[-1] = X[0]
    half = ni // 2
    X[ni - np.arange(half), 0, k_tip:] = X[np.arange(half), 0, k_tip:]
    X[..., 0, 1] = 0.0
    return X


def perturbed(X, k_tip, amp=0.1, seed=0):
    """``X`` with every node moved randomly by up to ``amp`` of its shortest edge (topology kept)."""
    rng = np.random.default_rng(seed)
    d = np.full(X.shape[:3], np.inf)
    for ax in range(3):
        e = np.linalg.norm(np.diff(X, axis=ax), axis=-1)
        e = np.where(e > 0, e, np.inf)
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[ax] = slice(0, -1)
        hi[ax] = slice(1, None)
        d[tuple(lo)] = np.minimum(d[tuple(lo)], e)
        d[tuple(hi)] = np.minimum(d[tuple(hi)], e)
    d = np.where(np.isfinite(d), d, 0.0)
    return enforce_topology(X + amp * d[..., None] * rng.uniform(-1.0, 1.0, X.shape), k_tip)


def deformation(X):
    """A smooth displacement field (keeps ``y = 0`` on the symmetry plane, moves the far field too)."""
    x, y, z = X[..., 0], X[..., 1], X[..., 2]
    return np.stack([0.04 * np.sin(0.7 * x + 0.5 * y) * np.cos(0.3 * z),
                     0.03 * y * np.sin(0.4 * x + 0.2 * z),
                     0.05 * np.cos(0.5 * x) * np.sin(0.6 * y + 0.3 * z + 0.5)], axis=-1)
