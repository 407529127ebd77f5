"""The validation studies of ``euler3d``, registered through ``benchsuite_studies`` (``benchsuite
validate`` lists and runs them; their units are stored beside their reports):

``euler3d-mesh`` (:mod:`.mesh_quality`)
    The quality of the generated O-H grids, where the extremes lie, and a figure.
``euler3d-lift`` (:mod:`.lift`)
    The steady lift slope on the grid levels, beside lifting-surface theory.
``euler3d-responses`` (:mod:`.responses`)
    The wing's four generalised coordinates below, near and above flutter (the paper's Fig. 9), and
    which mode flutters.
``euler3d-schemes`` (:mod:`.schemes`)
    Several coupling schemes, each at its own N, at one V*, against a reference run (the paper's Fig. 10).
``euler3d-boundary`` (:mod:`.boundary`)
    The flutter boundary across the experiment's Mach numbers, each at its mass ratio (the paper's Fig. 8).
"""

from __future__ import annotations

from benchsuite.hookspecs import hookimpl
from benchsuite_plugins.flow.euler3d.studies import boundary, lift, mesh_quality, responses, schemes

__all__ = ["benchsuite_studies"]


@hookimpl
def benchsuite_studies():
    return [mesh_quality.STUDY, lift.STUDY, responses.STUDY, schemes.STUDY, boundary.STUDY]
