"""What the finite-volume Euler solvers share, whatever their dimension.

``taichi_setup``
    Taichi's one initialisation, its thread count, the cache directory and the code digest that keys
    the caches.
``jst``
    The gas, the JST pressure sensor, the five-stage pseudo-time coefficients, and how a loop is split
    into Taichi tasks.
``dual_time``
    The BDF coefficients of a physical step (BDF1-3 with the trapezoidal start of BDF3) and the
    steady-state cache's atomic files.
``driver``
    The settings both solvers take and their checks, the steady start-up loop, the steady-state
    cache, and the error a failed flow raises.

``euler2d`` and ``euler3d`` import these (neither imports the other); what repeats between the two packages is what is honestly
different (their meshes, point-wise physics in 2 or 3 components, kernels and multigrid).
"""
