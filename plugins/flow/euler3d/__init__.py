"""``euler3d``: a time-accurate, deforming-mesh, cell-centred finite-volume Euler solver in Taichi (issue 16).

Laid out as :mod:`~benchsuite_plugins.flow.euler2d`:

``physics``
    Point-wise physics as ``@ti.func`` (primitive variables, ALE fluxes, characteristic far field).
``geometry``
    Face area vectors, hexahedron volumes and swept volumes from node coordinates.
``kernels``
    The ``@ti.data_oriented`` discretisation: the JST residual on the O-H grid, the geometric
    conservation law through swept volumes, the pseudo-time stage.
``reference``
    The same residual and geometry in vectorised numpy, the cross-check and the benchmarks' baseline.

No flow solver is registered yet.  Taichi is initialised by euler2d's
:func:`~benchsuite_plugins.flow.euler2d.ensure_taichi` (to move, with what else both solvers share, to
a common ``flow/fv`` package); importing this package never calls ``ti.init``.
"""
