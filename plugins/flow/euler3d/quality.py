"""Metrics and quality of the 3D O-H grid (:mod:`~benchsuite_plugins.flow.euler3d.mesh`), and its figure.

The measures follow euler2d's (:func:`benchsuite_plugins.flow.euler2d.mesh.mesh_quality`) in 3D:
positive volumes, skewness, aspect ratio, neighbour volume ratios in ``i``, ``j`` and ``k``, the
wall spacing, the far-field distance, and where each extreme lies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["ORIENTATION", "cell_volumes", "face_vectors", "mesh_quality", "plot_mesh", "quality_extremes",
           "quality_fields"]

# The (i, j, k) frame of the layout is right-handed in (x, y, z) (i over the upper surface first), as
# the euler3d kernels' formulas take it.
ORIENTATION = 1.0


def face_vectors(X: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Face area vectors of the three families, each pointing toward increasing index.

    Returns
    -------
    Si, Sj, Sk : ndarray
        ``Si[i, j, k]`` of the face ``i = const`` between node rows ``j..j+1``, ``k..k+1``, shape
        ``(ni + 1, nj, nk, 3)``; ``Sj`` ``(ni, nj + 1, nk, 3)``; ``Sk`` ``(ni, nj, nk + 1, 3)``.

    Notes
    -----
    A bilinear quadrilateral's area vector is half the cross product of its diagonals,
    :math:`S = \\tfrac12 (p_2 - p_0) \\times (p_3 - p_1)` (exact for a non-planar face; the six
    of a cell sum to zero exactly), times :data:`ORIENTATION` (+1: the layout's frame is right-handed).
    """
    s = 0.5 * ORIENTATION
    Si = s * np.cross(X[:, 1:, 1:] - X[:, :-1, :-1], X[:, :-1, 1:] - X[:, 1:, :-1])
    Sj = s * np.cross(X[1:, :, 1:] - X[:-1, :, :-1], X[1:, :, :-1] - X[:-1, :, 1:])
    Sk = s * np.cross(X[1:, 1:] - X[:-1, :-1], X[:-1, 1:] - X[1:, :-1])
    return Si, Sj, Sk


def _face_centres(X: NDArray):
    ci = 0.25 * (X[:, 1:, 1:] + X[:, :-1, :-1] + X[:, :-1, 1:] + X[:, 1:, :-1])
    cj = 0.25 * (X[1:, :, 1:] + X[:-1, :, :-1] + X[1:, :, :-1] + X[:-1, :, 1:])
    ck = 0.25 * (X[1:, 1:] + X[:-1, :-1] + X[:-1, 1:] + X[1:, :-1])
    return ci, cj, ck


def cell_volumes(X: NDArray) -> NDArray:
    """Cell volumes ``(ni, nj, nk)``, positive for a valid cell of the layout.

    Notes
    -----
    The divergence theorem over the six faces of :func:`face_vectors` (the volume the fluxes see):

    .. math:: V = \\tfrac13 \\sum_f (\\bar x_f - x_0) \\cdot S_f^{out}

    with :math:`\\bar x_f` the mean of a face's nodes and :math:`x_0` the cell's first node (which
    leaves the sum unchanged and keeps the round-off of small cells small).
    """
    Si, Sj, Sk = face_vectors(X)
    ci, cj, ck = _face_centres(X)
    x0 = X[:-1, :-1, :-1]
    v = np.sum((ci[1:] - x0) * Si[1:] - (ci[:-1] - x0) * Si[:-1], axis=-1)
    v += np.sum((cj[:, 1:] - x0) * Sj[:, 1:] - (cj[:, :-1] - x0) * Sj[:, :-1], axis=-1)
    v += np.sum((ck[:, :, 1:] - x0) * Sk[:, :, 1:] - (ck[:, :, :-1] - x0) * Sk[:, :, :-1], axis=-1)
    return v / 3.0


def _edges(X: NDArray):
    ei = 0.25 * (X[1:, :-1, :-1] - X[:-1, :-1, :-1] + X[1:, 1:, :-1] - X[:-1, 1:, :-1]
                 + X[1:, :-1, 1:] - X[:-1, :-1, 1:] + X[1:, 1:, 1:] - X[:-1, 1:, 1:])
    ej = 0.25 * (X[:-1, 1:, :-1] - X[:-1, :-1, :-1] + X[1:, 1:, :-1] - X[1:, :-1, :-1]
                 + X[:-1, 1:, 1:] - X[:-1, :-1, 1:] + X[1:, 1:, 1:] - X[1:, :-1, 1:])
    ek = 0.25 * (X[:-1, :-1, 1:] - X[:-1, :-1, :-1] + X[1:, :-1, 1:] - X[1:, :-1, :-1]
                 + X[:-1, 1:, 1:] - X[:-1, 1:, :-1] + X[1:, 1:, 1:] - X[1:, 1:, :-1])
    return ei, ej, ek


def quality_fields(mesh) -> dict[str, NDArray]:
    """Per-cell measures, ``(ni, nj, nk)`` unless noted.

    ``volume``; ``skewness_ij``, ``skewness_jk``, ``skewness_ik``, the ``|cos|`` of the angle between
    the cell's mean ``i`` and ``j`` (in the section, euler2d's measure), ``j`` and ``k``, ``i`` and
    ``k`` edges (0 for orthogonal edges; ``ik`` is about the sine of the leading-edge sweep on the
    wing, 0.73, since the span stations are streamwise sections); ``skewness``, their largest; ``aspect``, its longest mean edge over its shortest;
    ``ratio_i`` (periodic), ``ratio_j`` (``(ni, nj - 1, nk)``), ``ratio_k`` (``(ni, nj, nk - 1)``), the
    larger ratio of the volumes of neighbours in each direction; ``wall_height`` (``(ni, k_tip)``),
    the wall cells' mean ``j`` edge length.
    """
    X = mesh.X
    vol = cell_volumes(X)
    e = _edges(X)
    ln = [np.linalg.norm(v, axis=-1) for v in e]
    ij, jk, ik = (np.abs(np.sum(e[p] * e[q], axis=-1)) / (ln[p] * ln[q]) for p, q in ((0, 1), (1, 2), (0, 2)))
    L = np.stack(ln)
    prev = np.roll(vol, 1, axis=0)
    return dict(
        volume=vol,
        skewness_ij=ij, skewness_jk=jk, skewness_ik=ik,
        skewness=np.maximum(np.maximum(ij, jk), ik),
        aspect=L.max(axis=0) / L.min(axis=0),
        ratio_i=np.maximum(vol / prev, prev / vol),
        ratio_j=np.maximum(vol[:, 1:] / vol[:, :-1], vol[:, :-1] / vol[:, 1:]),
        ratio_k=np.maximum(vol[:, :, 1:] / vol[:, :, :-1], vol[:, :, :-1] / vol[:, :, 1:]),
        wall_height=ln[1][:, 0, : mesh.k_tip],
    )


def _centre(X, i, j, k):
    return tuple(float(v) for v in X[i:i + 2, j:j + 2, k:k + 2].reshape(-1, 3).mean(axis=0))


def quality_extremes(mesh, fields: dict | None = None) -> dict[str, tuple]:
    """Where the extremes of :func:`mesh_quality` lie: ``(i, j, k, x, y, z)`` of the cell (its
    centre) with the smallest volume and the largest skewness, aspect ratio and volume ratios."""
    q = quality_fields(mesh) if fields is None else fields
    out = {}
    for name, a, pick in (("min_volume", q["volume"], np.argmin), ("max_skewness", q["skewness"], np.argmax),
                          ("max_skewness_ij", q["skewness_ij"], np.argmax),
                          ("max_aspect_ratio", q["aspect"], np.argmax), ("max_volume_ratio_i", q["ratio_i"], np.argmax),
                          ("max_volume_ratio_j", q["ratio_j"], np.argmax), ("max_volume_ratio_k", q["ratio_k"], np.argmax)):
        i, j, k = (int(v) for v in np.unravel_index(int(pick(a)), a.shape))
        out[name] = (i, j, k, *_centre(mesh.X, i, j, k))
    return out


def far_field_distance(mesh) -> float:
    """Smallest distance from a wall node to a far-field node (the ``j = nj`` and ``k = nk`` faces), root chords."""
    far = np.concatenate([mesh.X[:, -1].reshape(-1, 3), mesh.X[:, :, -1].reshape(-1, 3)])
    d, _ = cKDTree(far).query(mesh.wall_points)
    return float(d.min())


def mesh_quality(mesh, fields: dict | None = None) -> dict[str, float]:
    """Quality of a grid.

    Returns
    -------
    dict
        ``min_volume`` (must be > 0), ``max_skewness`` (all three angles), ``max_skewness_ij`` (in the
        section), ``max_wall_skewness_ij`` (the wall layer's, in the section),
        ``wall_spacing`` (mean first-cell height), ``min_wall_spacing``, ``max_aspect_ratio``,
        ``max_volume_ratio_i``, ``_j``, ``_k``, ``far_field_distance`` (root chords), ``n_cells``,
        ``coordinate_bytes``; :func:`quality_extremes` says where the extremes lie.
    """
    q = quality_fields(mesh) if fields is None else fields
    return dict(
        min_volume=float(q["volume"].min()),
        max_skewness=float(q["skewness"].max()),
        max_skewness_ij=float(q["skewness_ij"].max()),
        max_wall_skewness_ij=float(q["skewness_ij"][:, 0, : mesh.k_tip].max()),
        wall_spacing=float(q["wall_height"].mean()),
        min_wall_spacing=float(q["wall_height"].min()),
        max_aspect_ratio=float(q["aspect"].max()),
        max_volume_ratio_i=float(q["ratio_i"].max()),
        max_volume_ratio_j=float(q["ratio_j"].max()),
        max_volume_ratio_k=float(q["ratio_k"].max()),
        far_field_distance=far_field_distance(mesh),
        n_cells=int(mesh.n_cells),
        coordinate_bytes=int(mesh.X.nbytes),
    )


def plot_mesh(mesh, path: str | Path, station: int | None = None) -> Path:
    """Write :func:`mesh_figure` to ``path``."""
    import matplotlib.pyplot as plt

    fig = mesh_figure(mesh, station)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def mesh_figure(mesh, station: int | None = None):
    """A figure of the surface grid (the wall seen from above, with the closed tip), of one span
    station's cut (near the section and whole), ``station`` (node ``k``) default mid-span, and of
    the spanwise cut through mid-chord (the ``i = ni/4`` and ``3 ni/4`` grid surfaces) at the tip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    X = mesh.X
    ni, kt = mesh.ni, mesh.k_tip
    k = mesh.k_wing // 2 if station is None else int(station)
    fig, ax = plt.subplots(1, 4, figsize=(20, 5))
    up = X[: ni // 2 + 1, 0, : kt + 1]  # upper surface, trailing edge to leading edge
    for a in (up, up.transpose(1, 0, 2)):
        for line in a:
            ax[0].plot(line[:, 0], line[:, 1], "k-", lw=0.4)
    ax[0].set(aspect="equal", xlabel="x / c_r", ylabel="y / c_r", title=f"upper surface ({mesh.level})")
    for a, zoom in ((ax[1], True), (ax[2], False)):
        P = X[:, :, k]
        for line in P:
            a.plot(line[:, 0], line[:, 2], "b-", lw=0.3)
        for line in P.transpose(1, 0, 2):
            a.plot(line[:, 0], line[:, 2], "b-", lw=0.3)
        a.plot(P[:, 0, 0], P[:, 0, 2], "k-", lw=1.0)
        if zoom:
            x0, x1 = P[:, 0, 0].min(), P[:, 0, 0].max()
            pad = 0.15 * (x1 - x0)
            a.set(xlim=(x0 - pad, x1 + pad), ylim=(-0.6 * (x1 - x0), 0.6 * (x1 - x0)))
        a.set(aspect="equal", xlabel="x / c_r", ylabel="z / c_r",
              title=f"station k = {k} (wall y = {X[0, 0, k, 1]:.3f})" + (" near the wall" if zoom else ""))
    b = X[0, 0, mesh.k_wing, 1]
    for i in (ni // 4, 3 * ni // 4):
        S = X[i, :, :, :]
        for line in S:
            ax[3].plot(line[:, 1], line[:, 2], "b-", lw=0.3)
        for line in S.transpose(1, 0, 2):
            ax[3].plot(line[:, 1], line[:, 2], "b-", lw=0.3)
        ax[3].plot(S[0, : kt + 1, 1], S[0, : kt + 1, 2], "k-", lw=1.0)
    ax[3].set(xlim=(b - 0.08, b + 0.08), ylim=(-0.06, 0.06), aspect="equal", xlabel="y / c_r", ylabel="z / c_r",
              title="mid-chord spanwise cut at the closed tip")
    fig.tight_layout()
    return fig
