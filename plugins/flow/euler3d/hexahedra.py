"""Geometry of hexahedral cells from their corner nodes, as Taichi functions.

Face area vectors
-----------------
A face with corners :math:`\\mathbf{a}, \\mathbf{b}, \\mathbf{c}, \\mathbf{d}` in order around it (a
bilinear, in general non-planar quadrilateral) has the area vector

.. math::
    \\mathbf{S} = \\tfrac12 (\\mathbf{c} - \\mathbf{a}) \\times (\\mathbf{d} - \\mathbf{b}),

the exact vector area of every surface bounded by its four edges (it depends on the edge loop
only), so the six face vectors of a closed cell, each edge traversed once each way, sum to zero
(Blazek 2005, sec. 5.2, eqn 5.8).

Volumes
-------
By the divergence theorem with :math:`\\nabla \\cdot \\mathbf{x} = 3`, a cell's volume is
:math:`\\tfrac13 \\oint \\mathbf{x} \\cdot d\\mathbf{S}`; with each face's integral taken as its
centroid (mean of its corners) times its area vector,

.. math::
    V = \\tfrac13 \\sum_{f=1}^{6} (\\bar{\\mathbf{x}}_f - \\mathbf{x}_r) \\cdot \\mathbf{S}_f

(Blazek sec. 5.2, eqn 5.13; :math:`\\mathbf{x}_r` the mean of the eight corners: it drops out
because :math:`\\sum_f \\mathbf{S}_f = 0`, and keeps the round-off that of the cell's size, not of its
distance from the origin).  This is the trilinear hexahedron's exact volume (checked against Gauss
quadrature of the Jacobian in the tests).

Swept volumes
-------------
The volume a face sweeps from the node positions :math:`X^a` to :math:`X^b` is the volume of the
hexahedron whose bottom is the face at :math:`X^a` and whose top is the face at :math:`X^b`, by the
same formula (positive when the face moves along its normal).  The bottom and top of that
hexahedron are the cell's own faces at the two times, and each of its four side faces is shared,
with opposite orientation, by the hexahedron of the face on the other side of that edge, so for
every cell, exactly up to round-off,

.. math::
    \\sum_{f} \\pm \\delta V_f = V(X^b) - V(X^a)

(signs: outward).  This identity is what makes the geometric conservation law hold for any
backward-difference scheme (:mod:`~benchsuite_plugins.flow.euler3d.kernels`).
"""


import taichi as ti

__all__ = ["hex_volume", "quad_vector"]


@ti.func
def quad_vector(a, b, c, d):
    """Area vector :math:`\\tfrac12 (\\mathbf{c} - \\mathbf{a}) \\times (\\mathbf{d} - \\mathbf{b})` of the
    quadrilateral ``a, b, c, d`` (right-handed about the order of its corners)."""
    return 0.5 * (c - a).cross(d - b)


@ti.func
def _face_term(a, b, c, d, r):
    return (0.25 * (a + b + c + d) - r).dot(quad_vector(a, b, c, d))


@ti.func
def hex_volume(p000, p100, p010, p110, p001, p101, p011, p111):
    """Volume of the hexahedron with corners ``p[a][b][c]`` (``a, b, c`` its three index directions,
    right-handed), by the face-centroid formula (module notes)."""
    r = 0.125 * (p000 + p100 + p010 + p110 + p001 + p101 + p011 + p111)
    v = (_face_term(p100, p110, p111, p101, r) - _face_term(p000, p010, p011, p001, r)
         + _face_term(p010, p011, p111, p110, r) - _face_term(p000, p001, p101, p100, r)
         + _face_term(p001, p101, p111, p011, r) - _face_term(p000, p100, p110, p010, r))
    return v / 3.0
