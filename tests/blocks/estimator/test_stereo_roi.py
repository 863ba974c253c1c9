"""The stereo crop at the image edge: zero padding gives every column the full search.

Ground truth: the renderer's depth buffer of a target that fills the view at
6.5 m, and the unpadded crop (the image itself) for a region well inside it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.stereo import StereoConfig, stereo_points
from rpo.blocks.estimator.stereo_roi import crop_pair, crop_slices
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.render import Renderer

SUN_C = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])


@pytest.fixture(scope="module")
def close_frame():
    q = Rotation.from_euler("xyz", [5, -8, 10], degrees=True).as_quat()
    return Renderer().render(np.array([0.3, -6.5, 0.1]), q, SUN_C)


def test_inside_the_image_the_crop_is_the_plain_slice():
    rng = np.random.default_rng(0)
    left, right = (rng.integers(0, 255, (480, 640), dtype=np.uint8) for _ in range(2))
    config = StereoConfig(num_disparities=48)
    lc, rc, (dv, du), (v0, v1), (u0, u1) = crop_pair(left, right, (200, 150, 400, 300), config)
    rows, cols, _, _ = crop_slices((200, 150, 400, 300), config, left.shape)
    np.testing.assert_array_equal(lc, left[rows, cols])
    np.testing.assert_array_equal(rc, right[rows, cols])
    assert (v0 + 0, u0 + 0) == (rows.start + dv, cols.start + du)


def test_padding_keeps_the_region_where_the_image_ends():
    left = np.arange(480 * 640, dtype=np.uint32).reshape(480, 640).astype(np.uint8)
    config = StereoConfig(num_disparities=112)
    lc, _, (dv, du), (v0, v1), (u0, u1) = crop_pair(left, left, (0, 0, 640, 480), config)
    # the region's pixels sit at (dv, du) in the crop, unchanged, with black columns either side
    np.testing.assert_array_equal(lc[dv:dv + v1 - v0, du:du + u1 - u0], left)
    reach = 112 + 17 // 2 + 1
    assert du == reach and lc.shape[1] == 640 + 2 * reach and not lc[:, :du].any()


def test_close_range_target_filling_the_view_is_matched_to_both_edges(close_frame):
    rig, fr = StereoRig(), close_frame
    cols = np.flatnonzero(fr.mask.any(axis=0))
    assert cols[0] < 20 and cols[-1] > 540  # the target overflows the view: the case of interest
    st = stereo_points(fr.left, fr.right, rig, StereoConfig(num_disparities=112, thin_fraction=1.0,
                                                            max_points=0))
    u, v = st.pixels[:, 0].astype(int), st.pixels[:, 1].astype(int)
    # without padding BM leaves 112 + 9 columns at each edge unmatched: 240 of 640
    # (a left pixel at u < d is not in the right image: measured 73, unpadded 119)
    assert u.min() < 100 and u.max() > 540, (u.min(), u.max())
    # and what it matches there is right: depth against the depth buffer (the stereo bias ~1-2 cm)
    z = -st.points_C[:, 1]  # boresight -Y_C
    edge = (u < 121) | (u >= 640 - 121)
    on = fr.mask[v, u]
    err = np.abs(z - fr.depth[v, u])[edge & on]
    assert edge.sum() > 2000 and on[edge].mean() > 0.99
    assert np.median(err) < 0.03 and np.quantile(err, 0.95) < 0.15, (np.median(err), np.quantile(err, 0.95))
