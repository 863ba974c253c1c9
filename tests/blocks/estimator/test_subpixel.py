"""Sub-pixel disparity refinement against independent ground truth.

References: a textured plane ray-cast into both cameras at a known
non-integer disparity (independent of OpenCV and of the renderer), and the
renderer's own depth buffer on the solar paddle, where StereoBM's parabola
fit locks to whole pixels.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rpo.blocks.estimator.stereo import StereoConfig, disparity_map, stereo_points
from rpo.blocks.estimator.subpixel import refine_disparity, window_ssd
from rpo.blocks.scene.rig import StereoRig

from test_stereo import _textured_plane  # same directory (rootdir import mode); an independent ray caster

RIG = StereoRig()
BM_ONLY = StereoConfig(subpixel_refine=False)


@pytest.fixture(scope="module", params=[19.3, 19.5, 19.7])
def plane(request):
    """Fronto-parallel plane at disparity d (fractional part 0.3 / 0.5 / 0.7 px)."""
    d = request.param
    left, right, depth = _textured_plane([0.0, 0.0, RIG.fx * RIG.baseline / d], [0.0, 0.0, -1.0],
                                         [1.0, 0.0, 0.0], seed=3)
    # windows that straddle the plane's edge mix in the black background: keep the interior
    interior = cv2.erode(np.isfinite(depth).astype(np.uint8), np.ones((41, 41), np.uint8)) > 0
    return d, left, right, interior


def test_known_fractional_disparity_recovered(plane):
    d, left, right, interior = plane
    bm = disparity_map(left, right, BM_ONLY)
    # gate=None: the minimiser itself, everywhere (the default gate leaves this unlocked texture to BM)
    refined = refine_disparity(left, right, bm, BM_ONLY.window, dark=BM_ONLY.dark_threshold, gate=None)
    k = interior & (bm > 0)
    assert k.sum() > 10000  # ~17 000 interior pixels
    err = np.abs(refined[k] - d)
    # measured: p95 0.01-0.025 px, max 0.04 px
    assert np.percentile(err, 95) <= 0.05 and np.median(err) <= 0.05, (np.median(err), np.percentile(err, 95))


def test_refinement_lowers_cost_and_stays_within_one_pixel(plane):
    d, left, right, _ = plane
    bm = disparity_map(left, right, BM_ONLY)
    refined = refine_disparity(left, right, bm, BM_ONLY.window, dark=BM_ONLY.dark_threshold, gate=None)
    np.testing.assert_array_equal(refined > 0, bm > 0)
    v = bm > 0
    assert np.all(np.abs(refined[v] - bm[v]) <= 1.0 + 1e-6)
    q_bm = window_ssd(left, right, bm, BM_ONLY.window, dark=BM_ONLY.dark_threshold)[v]
    q_ref = window_ssd(left, right, refined, BM_ONLY.window, dark=BM_ONLY.dark_threshold)[v]
    assert np.all(q_ref <= q_bm * (1 + 1e-5) + 1e-3)
    # the cost is a true SSD: brute force at one pixel, whole-pixel disparity
    vv, uu = np.argwhere(v)[len(np.argwhere(v)) // 2]
    whole = np.zeros_like(bm)
    whole[vv, uu] = 19.0
    h = BM_ONLY.window // 2
    L = cv2.GaussianBlur(left.astype(np.float32), (0, 0), 1.0)[vv - h:vv + h + 1, uu - h:uu + h + 1]
    R = cv2.GaussianBlur(right.astype(np.float32), (0, 0), 1.0)[vv - h:vv + h + 1, uu - 19 - h:uu - 19 + h + 1]
    diff = (L - R).astype(float)
    np.testing.assert_allclose(window_ssd(left, right, whole, BM_ONLY.window)[vv, uu],
                               np.sum((diff - diff.mean()) ** 2), rtol=1e-4)


def test_empty_disparity_is_returned_unchanged():
    z = np.zeros((60, 80), np.uint8)
    out = refine_disparity(z, z, np.zeros((60, 80), np.float32), 17)
    assert out.shape == (60, 80) and not out.any()


@pytest.fixture(scope="module")
def paddle_frame():
    """The closed-loop pose at t = 600 s (paddle edge-on in the sun) and its paddle pixels."""
    render = pytest.importorskip("rpo.renderer.render")
    ren = render.Renderer()
    q = np.array([0.261921, -0.010008, 0.011425, 0.96497])
    r = np.array([-0.084942, -20.636174, -0.045358])
    sun = np.array([0.016807, 0.862534, -0.50572])
    fr = ren.render(r, q, sun / np.linalg.norm(sun), frame=6000)
    faces = ren.backend.view(*render.camera_pose(RIG, r, q, 0))[1]
    material = np.where(faces >= 0, ren.target.face_material[np.maximum(faces, 0)], -1)
    return fr, material


def test_rendered_paddle_disparity_against_depth_buffer(paddle_frame):
    fr, material = paddle_frame
    truth = RIG.fx * RIG.baseline / fr.depth
    errors = {}
    for refine in (False, True):
        # every valid pixel kept (no thinning), so every one is refined
        res = stereo_points(fr.left, fr.right, RIG, StereoConfig(subpixel_refine=refine, thin_fraction=1.0,
                                                                 max_points=0))
        for m in (0, 1):  # 0: bus, 1: solar paddle
            k = res.valid & (material == m)
            assert k.sum() > 3000
            errors[refine, m] = np.median(np.abs(res.disparity[k] - truth[k]))
    # measured: paddle 0.31 px (BM, locked to whole pixels) -> 0.043 px (the default gate; ungated
    # 0.042 px); bus 0.045 -> 0.045 px
    assert errors[False, 1] > 0.2, errors  # the reference shows BM's bias, so the bound below means something
    assert errors[True, 1] <= 0.06, errors
    assert errors[True, 0] <= 0.06, errors
