"""MeasurementPipeline: the stages compose into measure, failures stop at their stage."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.renderer.render import Renderer

R_TRUE = np.array([0.3, -18.2, -0.2])
Q_TRUE = Rotation.from_euler("xyz", [6, -4, 8], degrees=True).as_quat()
SUN_C = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])


@pytest.fixture(scope="module")
def setup():
    frame = Renderer().render(R_TRUE, Q_TRUE, SUN_C)
    q0 = (Rotation.from_rotvec(np.radians([2.0, -1.0, 1.5])) * Rotation.from_quat(Q_TRUE)).as_quat()
    return VisionEstimatorBlock().pipeline, frame.left, frame.right, q0, R_TRUE + [0.1, 0.2, -0.1]


def test_measure_is_its_stages_in_order(setup):
    pipe, left, right, q0, r0 = setup
    m = pipe.measure(5.0, left, right, q0, r0)
    assert m.ok, m.reason
    assert list(m.timings_ms) == ["decode", "front_surface", "stereo", "icp"]
    surf = pipe.front_surface(q0, r0)
    st = pipe.match(left, right, surf, pipe.nearest_depth(q0, r0))
    res = pipe.register_points(st.points_C, q0, r0, surf)
    # the same calls in the same order: bit-identical, not merely close
    np.testing.assert_array_equal(m.r_CT_C, res.r_CT_C)
    np.testing.assert_array_equal(m.q_TC, res.q_TC)
    assert (m.n_points, m.n_model_points, m.iterations) == (st.n_points, surf.n_points, res.iterations)
    assert np.linalg.norm(m.r_CT_C - R_TRUE) < 0.2  # a few cm at 18 m (test_block.py's limits)


def test_match_uses_the_surface_roi_only_when_asked(setup):
    pipe, left, right, q0, r0 = setup
    surf = pipe.front_surface(q0, r0)
    u0, v0, u1, v1 = surf.roi
    st = pipe.match(left, right, surf)
    assert pipe.use_roi and st.n_points > 100
    assert np.all((st.pixels[:, 0] >= u0) & (st.pixels[:, 0] < u1))
    assert np.all((st.pixels[:, 1] >= v0) & (st.pixels[:, 1] < v1))


@pytest.mark.parametrize("case,reason,stages", [
    ("small_right", "bad image: img_right", []),
    ("black", "no stereo points", ["decode", "front_surface", "stereo"]),
    ("looking_away", "no model surface visible", ["decode", "front_surface"]),
])
def test_failure_stops_at_its_stage_with_the_prediction(setup, case, reason, stages):
    pipe, left, right, q0, r0 = setup
    if case == "small_right":
        right = np.zeros((3, 3), np.uint8)
    elif case == "black":
        left, right = np.zeros_like(left), np.zeros_like(right)
    else:
        r0 = r0 + [0.0, 40.0, 0.0]  # target behind the camera: nothing visible
    m = pipe.measure(5.0, left, right, q0, r0)
    assert not m.ok and m.reason.startswith(reason), m.reason
    assert list(m.timings_ms) == stages  # a stage that raised records no time
    np.testing.assert_array_equal(m.r_CT_C, r0)  # the filters coast on the prediction
