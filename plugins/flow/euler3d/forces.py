"""Generalised aerodynamic forces on the deformed wall of the O-H grid.

.. math::
    F_i = -\\int_{S_w} (p - p_\\infty)\\, \\phi_i \\cdot n \\, dS
        \\approx -\\sum_{f \\in \\text{wall}} (p_f - p_\\infty)\\, \\bar\\phi_{i,f} \\cdot S_f

with :math:`n` the wall's normal out of the wing (into the fluid: the ``j = 0`` faces' area vectors
``S_f`` point toward increasing ``j``), :math:`p_f` the pressure of the wall cell (the wall's
one-sided value, as euler2d's forces take it) and :math:`\\bar\\phi_{i,f}` the mean of mode ``i``'s
displacement at the face's four nodes (Bisplinghoff, Ashley & Halfman, *Aeroelasticity*, 1955,
sec. 9-2: the virtual work of the pressure in mode ``i``).  The faces are those of the wing,
``k < k_tip``; past the tip the ``j = 0`` face is the cut, through which no force acts.  Units are
those of the grid and the pressure (lengths in root chords, pressure over :math:`\\rho_\\infty
U_\\infty^2`); the structure's nondimensional form is :func:`~benchsuite_plugins.flow.euler3d.scaling`'s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from benchsuite_plugins.flow.euler3d.quality import face_vectors

__all__ = ["generalized_forces", "wall_face_modes"]


def wall_face_modes(node_modes: NDArray, k_tip: int) -> NDArray:
    """Mode displacements at the wall faces' centres: the mean of each face's four nodes.

    ``node_modes`` has shape ``(n_modes, ni + 1, nk + 1, 3)`` (the wall nodes ``j = 0``) or
    ``(n_modes, ni + 1, nj + 1, nk + 1, 3)`` (every node; the wall's are taken); returns
    ``(n_modes, ni, k_tip, 3)``."""
    m = np.asarray(node_modes, float)
    if m.ndim == 5:
        m = m[:, :, 0]
    w = m[:, :, : k_tip + 1]
    return 0.25 * (w[:, :-1, :-1] + w[:, 1:, :-1] + w[:, :-1, 1:] + w[:, 1:, 1:])


def generalized_forces(X: NDArray, k_tip: int, p_wall: NDArray, p_inf: float, face_modes: NDArray) -> NDArray:
    """``F_i`` of the module notes on the grid ``X`` (its current, deformed position).

    Parameters
    ----------
    X : ndarray, shape (ni + 1, nj + 1, nk + 1, 3)
        Node coordinates.
    p_wall : ndarray, shape (ni, k_tip) or (ni, nk)
        Pressure of the wall cells ``(i, 0, k)``.
    face_modes : ndarray, shape (n_modes, ni, k_tip, 3)
        :func:`wall_face_modes`.
    """
    _, Sj, _ = face_vectors(np.asarray(X, float))
    S = Sj[:, 0, :k_tip]                                       # (ni, k_tip, 3), out of the wing
    dp = np.asarray(p_wall, float)[:, :k_tip] - float(p_inf)
    load = -dp[..., None] * S                                  # the force on each wall face
    return np.einsum("mikc,ikc->m", np.asarray(face_modes, float), load)
