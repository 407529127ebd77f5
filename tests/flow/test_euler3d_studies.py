"""The euler3d studies' own logic (their runs are slow; the mesh study's end-to-end test is in
test_euler3d_mesh.py)."""

from __future__ import annotations

import pytest

from benchsuite_plugins.flow.euler3d.studies.responses import _estimate, flutter_branch


def test_flutter_branch_is_the_largest_mode_near_the_reference_frequency():
    modes = [dict(growth_rate=5e-5, frequency=2.04, amplitude=0.003),      # noise far above
             dict(growth_rate=-0.0038, frequency=0.406, amplitude=3.0),    # the flutter branch
             dict(growth_rate=-0.03, frequency=1.35, amplitude=1.6),       # outside 0.5-2 x 0.4225
             dict(growth_rate=0.01, frequency=0.30, amplitude=0.01)]
    assert flutter_branch(modes, 0.4225)["frequency"] == 0.406
    assert flutter_branch(modes[:1], 0.4225) is None


def test_flutter_estimate_interpolates_the_branch_s_zero_growth():
    runs = [dict(vstar=0.45, branch=dict(growth_rate=0.02, frequency=0.38)),
            dict(vstar=0.30, branch=dict(growth_rate=-0.03, frequency=0.44)),
            dict(vstar=0.37, branch=dict(growth_rate=-0.01, frequency=0.41))]
    v, w = _estimate(runs)
    assert v == pytest.approx(0.37 + 0.08 * 1 / 3) and w == pytest.approx(0.41 - 0.03 / 3)
    assert _estimate(runs[1:]) is None
