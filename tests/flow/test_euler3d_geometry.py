"""The AGARD 445.6 geometry: the NACA 65A004 section from its table and the planform."""

import numpy as np
import pytest

from benchsuite_plugins.flow.euler3d.geometry import AGARD_445_6, NACA65A004_TABLE, half_thickness


def test_table_is_reproduced_at_its_nodes():
    x, y = NACA65A004_TABLE.T
    assert half_thickness(x, closed=False) == pytest.approx(y, abs=1e-15)
    # the closed section differs by the trailing-edge ramp only, and closes
    assert half_thickness(x) == pytest.approx(y - 0.00009 * x, abs=1e-15)
    assert half_thickness(1.0) == 0.0 and half_thickness(0.0) == 0.0


def test_maximum_thickness_is_four_percent_at_forty_to_forty_five_percent_chord():
    x = np.linspace(0.0, 1.0, 100001)
    for closed in (True, False):
        t = 2 * half_thickness(x, closed=closed)
        assert t.max() == pytest.approx(0.04, abs=2e-4)
        assert 0.40 <= x[np.argmax(t)] <= 0.45


def test_leading_edge_is_round():
    """y_t ~ sqrt(2 r_LE x): y_t / sqrt(x) tends to a finite nonzero limit (r_LE = 0.102 % c)."""
    x = np.array([1e-10, 1e-8, 1e-6])
    k = half_thickness(x) / np.sqrt(x)
    assert np.ptp(k) < 1e-3 * k[0]
    assert k[0] ** 2 / 2 == pytest.approx(0.00102, rel=0.02)


def test_monotone_between_nodes():
    """No wiggle: rising to the maximum node, falling after it, between every pair of nodes."""
    xn = NACA65A004_TABLE[:, 0]
    ymax_node = np.argmax(half_thickness(xn))
    for a, b, n in zip(xn[:-1], xn[1:], range(len(xn) - 1)):
        y = half_thickness(np.linspace(a, b, 201))
        d = np.diff(y)
        assert np.all(d >= -1e-15) if n < ymax_node else np.all(d <= 1e-15)


def test_planform_taper_sweep_and_volume():
    p = AGARD_445_6
    assert p.taper == pytest.approx(0.66, abs=0.001)
    # leading edge from the quarter-chord line: tan(L_LE) = tan 45 + (c_r - c_t) / (4 b)
    assert p.sweep_le_deg == pytest.approx(np.degrees(np.arctan(1 + (0.5587 - 0.3686) / (4 * 0.762))), abs=1e-12)
    assert p.sweep_le_deg == pytest.approx(46.73, abs=0.01)
    y = np.linspace(0, p.semispan, 7)
    xq = p.x_le(y) + p.chord(y) / 4
    assert np.diff(xq) / np.diff(y) == pytest.approx(np.ones(6))  # the quarter-chord line at 45 deg
    assert p.chord(p.semispan) == pytest.approx(0.3686) and p.x_le(0.0) == 0.0
    assert p.volume_frustum() == pytest.approx(0.13044, rel=2e-4)  # Yates' reference volume
    r = p.in_root_chords()
    assert r.root_chord == 1.0 and r.semispan == pytest.approx(0.762 / 0.5587) and r.sweep_le_deg == pytest.approx(p.sweep_le_deg)


def test_surface_is_the_section_scaled_by_the_local_chord():
    p = AGARD_445_6
    y = 0.3
    c, x0 = p.chord(y), p.x_le(y)
    xi = np.array([0.1, 0.4, 0.9])
    assert p.surface_z(x0 + xi * c, np.full(3, y)) == pytest.approx(c * half_thickness(xi))
    assert p.surface_z(np.array([x0 - 0.01]), np.array([y]))[0] == 0.0
