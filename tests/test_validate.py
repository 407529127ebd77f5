"""The harness's side of the studies (:mod:`benchsuite.validate`): stored, resumable units."""

from __future__ import annotations

import math

import numpy as np

from benchsuite.validate import Context


def test_a_computed_unit_reads_as_the_stored_one(tmp_path):
    """A unit's result is the same plain JSON whether computed now or read back later: numpy integers
    stay integers (not floats), NaN is ``None`` (the store keeps no NaN), tuples are lists."""
    def compute():
        return {"n": np.int64(12800), "x": np.float64(0.5), "unknown": math.nan, "where": (3, 4)}

    fresh = Context(out=tmp_path, options={}, commit="test").unit("k", {"a": 1}, compute)
    again = Context(out=tmp_path, options={}, commit="test").unit("k", {"a": 1}, compute)
    assert type(fresh["n"]) is int and fresh["unknown"] is None and fresh["where"] == [3, 4]
    assert (fresh.pop("reused"), again.pop("reused")) == (False, True)
    assert fresh == again
