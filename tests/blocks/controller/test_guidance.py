"""Waypoint guidance: quintic blend, derivatives, the default time table."""

import numpy as np
import pytest

from rpo.blocks.controller.guidance import WaypointTable, smoothstep5
from rpo.blocks.controller.spec import SPEC
from rpo.blocks.errors import ParameterError


def test_smoothstep_end_conditions_and_midpoint():
    assert smoothstep5(0.0) == (0.0, 0.0, 0.0)
    assert smoothstep5(1.0) == (1.0, 0.0, 0.0)
    s, ds, dds = smoothstep5(0.5)
    assert (s, ds, dds) == pytest.approx((0.5, 1.875, 0.0))  # 15/8 = peak slope of the quintic
    assert smoothstep5(-1.0) == (0.0, 0.0, 0.0) and smoothstep5(2.0) == (1.0, 0.0, 0.0)


def test_derivatives_match_finite_differences():
    table = WaypointTable(t=np.array([0.0, 100.0]), r_T=np.array([[0, 18, 0], [1, 18, 10.0]]))
    h = 1e-3
    for t in (10.0, 37.5, 50.0, 81.0):
        r_m, v_m, _ = table.reference(t - h)
        r_p, v_p, _ = table.reference(t + h)
        _, v, a = table.reference(t)
        np.testing.assert_allclose(v, (r_p - r_m) / (2 * h), rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(a, (v_p - v_m) / (2 * h), rtol=1e-5, atol=1e-12)


def _default_table():
    p = SPEC.resolve_params()
    return WaypointTable.from_params(p["wp_n"], p["wp_t"], p["wp_r_T"])


def test_default_table_matches_paper_fig14_notes():
    table = _default_table()
    A, B = np.array([0, 18.0, 0]), np.array([0, 18.0, 10.0])
    np.testing.assert_allclose(table.reference(5.0)[0], A)     # initial state
    np.testing.assert_allclose(table.reference(700.0)[0], B)   # "700 s is at [0,18,10]"
    np.testing.assert_allclose(table.reference(1000.0)[0], A)  # "1000 s at the initial position"
    r450, v450, _ = table.reference(450.0)                    # intermediate, going up
    assert 0.0 < r450[2] < 10.0 and v450[2] > 0.0
    r750, v750, _ = table.reference(750.0)                    # intermediate, going back
    assert 0.0 < r750[2] < 10.0 and v750[2] < 0.0
    # holds: no motion, no feedforward
    for t in (100.0, 600.0, 950.0, 1200.0):
        _, v, a = table.reference(t)
        assert not v.any() and not a.any()


def test_velocity_continuous_at_segment_joins():
    table = _default_table()
    for t in (200.0, 500.0, 700.0, 900.0):
        for k in (1, 2):  # velocity and acceleration both vanish at the joins
            assert np.abs(table.reference(t - 1e-6)[k]).max() < 1e-6
            assert np.abs(table.reference(t + 1e-6)[k]).max() < 1e-6


def test_unordered_times_raise():
    with pytest.raises(ParameterError, match="strictly increasing"):
        WaypointTable.from_params(3, [0.0, 10.0, 10.0], [0.0] * 9)
