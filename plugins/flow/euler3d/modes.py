"""A case's mode shapes: read, interpolated onto the grid's wall, and blended into the volume.

The data (``cases/agard445.6/agard_modes.csv``, the case's ``mode_shapes``) are displacements on
nodes of the wing's surface, upper and lower and the round tip cap, in metres; they lie on the
NACA 65A004 surface of :mod:`~benchsuite_plugins.flow.euler3d.geometry` to 3.1e-4 m (5.5e-4 root
chords).  The two surfaces' displacements differ (``dX`` by up to 5 % of a mode's amplitude, the
rotation of a plate's section about its mid-surface; ``dZ`` by 0.9 %), so the interpolation is in
3D over the surface nodes themselves, not on the mid-surface, and the grid's wall nodes, on the
same surface, take the value of their own side.  Lengths are divided by the case's
``length_unit`` (the root chord): the grid's unit.

Interpolation: scipy's ``RBFInterpolator``, thin-plate spline :math:`r^2 \\log r` with a linear
polynomial (Duchon 1977; Beckert & Wendland, Aerosp. Sci. Technol. 5, 2001, for aeroelastic
coupling), no smoothing: exact at the data's nodes.  Measured on this data: reproduced to 6e-10
grid units (1e-8 of a mode's amplitude); leaving out 10 % of the nodes at random, the largest error
at them is 0.2, 1.0, 1.5 and 0.5 % of modes 1-4's amplitudes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import RBFInterpolator

from benchsuite.api import BenchsuiteError
from benchsuite_plugins.flow.euler3d.geometry import Planform, half_thickness
from benchsuite_plugins.flow.euler3d.quality import cell_volumes

__all__ = ["ModeData", "case_mode_fields", "deform", "implied_mass", "mode_file", "read_modes", "volume_modes",
           "wall_modes"]


@dataclass(frozen=True)
class ModeData:
    """Mode shapes on data nodes: ``points`` ``(n, 3)`` and ``shapes`` ``(n_modes, n, 3)``, metres."""

    points: NDArray
    shapes: NDArray
    source: str = ""

    @property
    def n_modes(self) -> int:
        return self.shapes.shape[0]


def mode_file(case) -> Path:
    """The case's ``[structure] mode_shapes`` file, relative to the case file's folder."""
    name = case.structure.get("mode_shapes")
    if not name:
        raise BenchsuiteError(f"case {case.name!r}: [structure] names no mode_shapes file")
    base = Path(case.source).parent if case.source else Path(".")
    return base / name


def read_modes(path: str | Path, n_modes: int | None = None) -> ModeData:
    """Read a mode-shape CSV: one header line, then ``index, x, y, z`` and ``dX, dY, dZ`` per mode.

    Parameters
    ----------
    path : path
        The file.
    n_modes : int, optional
        The structure's number of modes: a file with another count is an error.

    Raises
    ------
    BenchsuiteError
        One line naming the file: missing, unreadable, not numeric, a wrong number of columns, too
        few nodes, a coordinate or displacement not finite, or a mode count that does not match.
    """
    path = Path(path)
    if not path.is_file():
        raise BenchsuiteError(f"mode shapes {path}: no such file")
    try:
        with open(path) as fh:
            header = fh.readline()
            rows = [line for line in fh if line.strip()]
        data = np.array([[float(v) for v in line.split(",")] for line in rows], dtype=float)
    except (OSError, UnicodeDecodeError) as exc:
        raise BenchsuiteError(f"mode shapes {path}: cannot read it ({exc.__class__.__name__})") from None
    except ValueError:
        raise BenchsuiteError(f"mode shapes {path}: malformed (a value that is not a number, or rows of unequal length)") from None
    ncol = len(header.split(","))
    if data.ndim != 2 or data.shape[0] < 4 or data.shape[1] != ncol or (ncol - 4) % 3 or ncol < 7:
        raise BenchsuiteError(f"mode shapes {path}: malformed (expected a header and at least 4 rows of "
                              f"index, x, y, z, then dX, dY, dZ per mode; got {data.shape[0]} rows of {data.shape[1] if data.ndim == 2 else 0} "
                              f"columns under a header of {ncol})")
    if not np.all(np.isfinite(data)):
        raise BenchsuiteError(f"mode shapes {path}: malformed (a value that is not finite)")
    m = (ncol - 4) // 3
    if n_modes is not None and m != n_modes:
        raise BenchsuiteError(f"mode shapes {path}: {m} modes, but the structure has {n_modes}")
    shapes = data[:, 4:].reshape(len(data), m, 3).transpose(1, 0, 2)
    return ModeData(points=data[:, 1:4].copy(), shapes=np.ascontiguousarray(shapes), source=str(path))


def interpolator(data: ModeData, length_unit: float, kernel: str = "thin_plate_spline") -> RBFInterpolator:
    """The RBF interpolant of all modes at once, in grid units (lengths divided by ``length_unit``)."""
    values = data.shapes.transpose(1, 0, 2).reshape(len(data.points), -1) / length_unit
    return RBFInterpolator(data.points / length_unit, values, kernel=kernel)


def wall_modes(mesh, data: ModeData, length_unit: float, kernel: str = "thin_plate_spline") -> NDArray:
    """The modes on the grid's distinct wall nodes (:attr:`Mesh3D.wall_points`), ``(n_modes, n_wall, 3)``,
    grid units.  The root's ``y`` displacement is set to 0, so the symmetry plane stays ``y = 0``."""
    pts = mesh.wall_points
    out = interpolator(data, length_unit, kernel)(pts).reshape(len(pts), data.n_modes, 3).transpose(1, 0, 2)
    out[:, pts[:, 1] == 0.0, 1] = 0.0
    return np.ascontiguousarray(out)


def _decay(s: NDArray) -> NDArray:
    """:math:`\\psi(s) = 1 - 3 s^2 + 2 s^3`: 1 with zero slope at the wall, 0 with zero slope at the far field."""
    s = np.clip(s, 0.0, 1.0)
    return 1.0 - s * s * (3.0 - 2.0 * s)


def volume_modes(mesh, wall: NDArray) -> NDArray:
    """Each mode's displacement of every node, ``(n_modes, ni + 1, nj + 1, nk + 1, 3)``, grid units.

    Notes
    -----
    An algebraic blend: on the ``j = 0`` face the wall's displacement ``d_w`` for ``k <= k_tip``
    and, along the cut, the tip station's, decaying spanwise as :math:`\\psi(\\sigma_k)`,
    :math:`\\sigma_k = (y_k - y_{tip}) / (y_{nk} - y_{tip})`; out along each ``j`` line
    :math:`\\xi(i, j, k) = \\psi(s_{ijk})\\, d(i, 0, k)`, ``s`` the arc length from the wall over the
    line's length.  :math:`\\psi` (:func:`_decay`) is 1 with zero slope at the wall, so that the thin
    wall cells move nearly rigidly, and 0 at the far field and the spanwise far field, which stay
    still.  The root plane's ``y`` displacement is 0.  The grid at amplitudes ``q`` is then
    :math:`X(q) = X_0 + \\sum_i q_i \\xi_i` (:func:`deform`).

    On the coarse grid with the agard445.6 modes (``q = 1``: a largest ``dZ`` of 0.0376 m), one mode
    alone first folds a cell at ``|q|`` = 20.4, 8.7, 3.8 and 5.7 for modes 1-4, either sign (mode 3 in
    the closed tip's last cell, where the section's thickness times the mode's spanwise slope moves
    neighbouring stations 0.0044 root chords apart by ``0.0012 q`` in ``y``; the others a quarter of
    the way out, inboard of the tip).
    """
    X = mesh.X
    ni, kt = mesh.ni, mesh.k_tip
    n = wall.shape[0]
    base = np.zeros((n, ni + 1, mesh.nk + 1, 3))
    base[:, :, : kt + 1] = wall[:, mesh.wall_index]
    y = X[0, 0, :, 1]
    sigma = (y[kt:] - y[kt]) / (y[-1] - y[kt])
    base[:, :, kt:] = base[:, :, kt : kt + 1] * _decay(sigma)[None, None, :, None]
    seg = np.linalg.norm(np.diff(X, axis=1), axis=-1)  # (ni+1, nj, nk+1)
    arc = np.concatenate([np.zeros((ni + 1, 1, mesh.nk + 1)), np.cumsum(seg, axis=1)], axis=1)
    psi = _decay(arc / arc[:, -1:])
    out = base[:, :, None] * psi[None, ..., None]
    out[:, :, :, 0, 1] = 0.0
    return out


def deform(X0: NDArray, fields: NDArray, q, where: str = "", check: bool = True) -> NDArray:
    """The grid at modal amplitudes ``q``, :math:`X = X_0 + \\sum_i q_i \\xi_i`, checked for folded cells
    (``check``; the solver's physical steps leave it to the kernels' own check of the moved grid:
    this one's numpy volumes took 83 ms a step on the coarse mesh, median of 7, measured beside a
    two-thread 3D run, where a step takes 2.0-2.6 s).

    Raises
    ------
    BenchsuiteError
        A cell's volume is not positive: names the amplitudes, the cell and ``where`` (a step, say).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (fields.shape[0],):
        raise BenchsuiteError(f"euler3d: {fields.shape[0]} modal amplitudes expected, got {q.shape}")
    X = X0 + np.tensordot(q, fields, axes=1)
    if not check:
        return X
    vol = cell_volumes(X)
    bad = int(np.argmin(vol))
    if vol.flat[bad] <= 0.0:
        i, j, k = np.unravel_index(bad, vol.shape)
        raise BenchsuiteError(f"{folds_text(q, where)}: cell ({i}, {j}, {k}) has volume {vol.flat[bad]:.3g} "
                              "(the deformation is too large for the grid)")
    return X


def folds_text(q, where: str = "") -> str:
    """``euler3d: the mesh folds at modal amplitudes q = [...] at ...``: the start of a folded grid's error."""
    amps = ", ".join(f"{v:.4g}" for v in np.asarray(q, dtype=float))
    return f"euler3d: the mesh folds at modal amplitudes q = [{amps}]{' ' + where if where else ''}"


def case_mode_fields(case, mesh, kernel: str = "thin_plate_spline") -> tuple[NDArray, NDArray]:
    """A case's modes on a grid: ``(wall, volume)`` of :func:`wall_modes` and :func:`volume_modes`,
    the file checked against the structure's mode count, lengths in the case's ``length_unit``."""
    from benchsuite.structure import structure_from_case

    st = structure_from_case(case)
    if "length_unit" not in st.params:
        raise BenchsuiteError(f"case {case.name!r}: [structure] lacks 'length_unit' (metres per grid unit)")
    data = read_modes(mode_file(case), n_modes=st.n_dof)
    wall = wall_modes(mesh, data, float(st.params["length_unit"]), kernel)
    return wall, volume_modes(mesh, wall)


def implied_mass(data: ModeData, generalized_masses, planform: Planform, n: int = 200) -> NDArray:
    """The wing mass each mode's modal mass implies, for a solid wing of one density, kg.

    Notes
    -----
    With mass per area :math:`\\rho_s t(x, y)`, ``t`` the section's thickness,
    :math:`m_i = \\rho_s \\int t\\, |\\phi_i|^2 dA`, so
    :math:`M_i = m_i \\int t\\, dA / \\int t\\, |\\phi_i|^2 dA`, the mode shapes taken on the upper
    surface (thin-plate spline in ``(x, y)``) and the integrals by the midpoint rule on ``n x n``
    cells of the planform (metres).  For the agard445.6 data: 1.740, 1.695, 1.736, 1.692 kg, mean
    1.716, against the test article's 1.867 (8.1 % lighter).
    """
    up = data.points[:, 2] >= 0.0
    f = RBFInterpolator(data.points[up, :2], data.shapes[:, up].transpose(1, 0, 2).reshape(up.sum(), -1),
                        kernel="thin_plate_spline")
    xi = (np.arange(n) + 0.5) / n
    y = xi * planform.semispan
    c = planform.chord(y)
    x = planform.x_le(y)[:, None] + xi[None, :] * c[:, None]
    t = 2.0 * c[:, None] * half_thickness(xi)[None, :]
    dA = planform.semispan / n * c[:, None] / n
    phi = f(np.stack([x.ravel(), np.broadcast_to(y[:, None], x.shape).ravel()], axis=-1)).reshape(n, n, -1, 3)
    w = t * dA
    return np.asarray(generalized_masses, dtype=float) * w.sum() / np.einsum("ab,abmc->m", w, phi**2)
