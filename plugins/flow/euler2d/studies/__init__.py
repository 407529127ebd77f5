"""The validation studies of ``euler2d``, registered through ``benchsuite_studies``.

``benchsuite validate`` lists and runs them; each writes its report under ``reports/<out>/`` and
stores what it computed as units beside it (``units/<kind>/<key>.json``), so that a later run rebuilds
the report from them (``--force`` recomputes):

``euler2d-mesh`` (:mod:`.mesh_quality`)
    The quality of the generated O-grids.
``euler2d-steady`` (:mod:`.steady`)
    Grid and far-field convergence of the transonic NACA 0012.
``euler2d-ct5`` (:mod:`.ct5`)
    The AGARD CT5 pitching loops and first harmonics (:mod:`.pitching`: the forced motion and
    Theodorsen's reference).
``euler2d-responses`` (:mod:`.responses`)
    Isogai Case A's responses below, at and above flutter.
``euler2d-transonic-dip`` (:mod:`.transonic_dip`)
    The flutter boundary against the Mach number.
"""

from __future__ import annotations

from benchsuite.hookspecs import hookimpl
from benchsuite_plugins.flow.euler2d.studies import ct5, mesh_quality, responses, steady, transonic_dip

__all__ = ["benchsuite_studies"]


@hookimpl
def benchsuite_studies():
    return [mesh_quality.STUDY, steady.STUDY, ct5.STUDY, responses.STUDY, transonic_dip.STUDY]
