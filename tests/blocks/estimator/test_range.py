"""Range 5-50 m: the disparity search follows the predicted range (issue 11 part 4).

Analytic references: ``d = fx b / z`` for the search, a box's nearest corner
for the depth; rendered pairs at 7 m (inside the old fixed 48 px search's
8.5 m limit) and the plain scenario at 40 m against the dynamics' truth.
"""

from __future__ import annotations

import numpy as np
import pytest
from scenario_runs import run_scenario
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.stereo_roi import disparities_for, nearest_depth
from rpo.blocks.frames import angle_between
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.render import Renderer

SUN_C = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])


@pytest.mark.parametrize("z, want", [(18.0, 32), (5.0, 112), (40.0, 16), (50.0, 16), (1.0, 256)])
def test_disparity_search_from_the_nearest_depth(z, want):
    rig = StereoRig()  # fx = 1014.9 px, b = 0.4 m: d = fx b / z, 1.2 x margin, rounded up to 16
    assert disparities_for(z, rig) == want
    assert disparities_for(z, rig) >= 1.2 * rig.fx * rig.baseline / z or want == 256


def test_nearest_depth_of_a_box_corner():
    corners = np.array([[x, y, z] for x in (-1.5, 1.5) for y in (-1.0, 1.0) for z in (-0.5, 0.5)])
    rig = StereoRig()
    # identity attitude, target 10 m along the boresight -Y_C: depth z_K = -y_C, nearest corner y_T = +1
    assert nearest_depth(corners, np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, -10.0, 0.0]), rig) == \
        pytest.approx(9.0)
    q = Rotation.from_euler("z", 90, degrees=True).as_quat()  # x_T now along the line of sight
    assert nearest_depth(corners, q, np.array([0.0, -10.0, 0.0]), rig) == pytest.approx(8.5)


def test_close_range_needs_the_range_sized_search():
    r = np.array([0.2, -7.0, 0.1])
    q = Rotation.from_euler("xyz", [5, -8, 10], degrees=True).as_quat()
    frame = Renderer().render(r, q, SUN_C)
    q0 = (Rotation.from_rotvec(np.radians([1.5, -1.0, 1.0])) * Rotation.from_quat(q)).as_quat()
    auto = VisionEstimatorBlock().pipeline.measure(0.0, frame.left, frame.right, q0, r + [0.05, 0.1, -0.05])
    assert auto.ok, auto.reason
    assert np.linalg.norm(auto.r_CT_C - r) <= 0.1 and np.degrees(angle_between(auto.q_TC, q)) <= 2.0
    # the fixed 48 px search of before reaches 8.5 m only: the near half of the target is lost
    fixed = VisionEstimatorBlock({"stereo_num_disparities": 48}).pipeline.measure(
        0.0, frame.left, frame.right, q0, r + [0.05, 0.1, -0.05])
    assert fixed.n_points < 0.7 * auto.n_points


def test_far_range_converges_in_position():
    run = run_scenario(np.radians([1.0, -1.0, 1.0]), range_m=40.0, stop=60.0, est={"r_CT_C0": [1.0, -38.0, 0.5]})
    after = run["t"] >= 30.0
    assert np.all(run["state"][after] == 2) and np.all(run["valid"][after])
    # at 40 m the stereo depth noise is ~5x that at 18 m; measured max 0.38 m (1 % of the range),
    # short of the 0.2 m: the velocity from noisy 40 m positions drifts between images
    assert run["pos_m"][after].max() <= 0.5, run["pos_m"][after].max()
    # attitude: single-image ICP at 40 m is 2-6 deg off even from the true pose (measured, 6 views),
    # so the filter holds ~6-12 deg, not the 2 deg of 18 m (docs/blocks/estimator.md, "Range"):
    # tracked, not flipped
    assert run["att_deg"][after].max() <= 15.0, run["att_deg"][after].max()


@pytest.mark.parametrize("z_near, far, want", [(15.0, 13, 17), (25.0, 13, 13), (25.0, 0, 17)])
def test_the_far_sad_window_applies_beyond_20_m(monkeypatch, z_near, far, want):
    import rpo.blocks.estimator.measurement as measurement

    used = []
    monkeypatch.setattr(measurement, "stereo_points", lambda left, right, rig, config, roi=None: used.append(config))
    pipe = VisionEstimatorBlock({"stereo_window_far": far}).pipeline
    img = np.zeros((480, 640), np.uint8)
    pipe.match(img, img, None, z_near)
    assert used[0].window == want
    assert used[0].num_disparities == disparities_for(z_near, pipe.rig)  # the search still follows the range
