"""Area-based stereo against ground truth: synthetic planes and rendered pairs."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError, PortError
from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.estimator.stereo import StereoConfig, reproject, stereo_points
from rpo.blocks.estimator.subpixel import LOCK_WINDOW
from rpo.blocks.scene.rig import StereoRig

RIG = StereoRig()


def _textured_plane(P0_K, normal_K, e1_K, half=(2.0, 1.5), texel=0.01, seed=0, noise=1.0):
    """Ray-cast a textured rectangle into both cameras (independent of the renderer).

    Returns the left image, the right image and the left depth (inf off the plane).
    """
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.normal(size=(1024, 1024)).astype(np.float32), (0, 0), 1.5)
    tex = np.clip(128 + 45 * tex / tex.std(), 0, 255).astype(np.float32)
    u, v = np.meshgrid(np.arange(RIG.width, dtype=float), np.arange(RIG.height, dtype=float))
    ray = np.stack([(u - RIG.cx) / RIG.fx, (v - RIG.cy) / RIG.fy, np.ones_like(u)], -1)
    n = np.asarray(normal_K, float) / np.linalg.norm(normal_K)
    e1 = np.asarray(e1_K, float) - n * (np.dot(e1_K, n))
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    images, depth = [], None
    for x_K in (RIG.left_centre_K, RIG.right_centre_K):
        t = ((np.asarray(P0_K) - x_K) @ n) / (ray @ n)
        X = x_K + t[..., None] * ray
        s1, s2 = (X - P0_K) @ e1, (X - P0_K) @ e2
        inside = (np.abs(s1) <= half[0]) & (np.abs(s2) <= half[1]) & (t > 0)
        img = cv2.remap(tex, (s1 / texel + 512).astype(np.float32), (s2 / texel + 512).astype(np.float32),
                        cv2.INTER_LINEAR)
        img = np.where(inside, img, 0.0) + rng.normal(0.0, noise, img.shape)
        images.append(np.clip(img, 0, 255).astype(np.uint8))
        depth = np.where(inside, t, np.inf) if depth is None else depth
    return images[0], images[1], depth


def _scores(res, depth, target):
    """Valid fraction of target pixels, median / p95 depth error [m], bad-pixel (> 1 px) rate."""
    v = res.valid & target
    z = RIG.fx * RIG.baseline / res.disparity[v]
    err_z = np.abs(z - depth[v])
    err_d = np.abs(res.disparity[v] - RIG.fx * RIG.baseline / depth[v])
    return v.sum() / target.sum(), np.median(err_z), np.percentile(err_z, 95), np.mean(err_d > 1.0)


@pytest.fixture(scope="module")
def tilted_plane():
    return _textured_plane([0.3, 0.2, 18.0], [0.3, 0.2, -1.0], [1.0, 0.0, 0.0])


def test_synthetic_plane_depth_and_frames(tilted_plane):
    left, right, depth = tilted_plane
    target = np.isfinite(depth)
    res = stereo_points(left, right, RIG, StereoConfig())
    valid, med, p95, bad = _scores(res, depth, target)
    # a perfectly textured plane: nearly every pixel, errors well under the 1 px ~ 0.8 m step
    assert valid > 0.95 and med < 0.05 and p95 < 0.15 and bad < 0.01
    assert not (res.valid & ~target).any()  # the dark-sky gate: nothing on the black background
    # frames: the points lie on the plane in {K}, seen along the boresight -Y_C
    p_K = res.points_C @ RIG.D_KC.T
    n = np.array([0.3, 0.2, -1.0]) / np.linalg.norm([0.3, 0.2, -1.0])
    assert np.median(np.abs((p_K - [0.3, 0.2, 18.0]) @ n)) < 0.05
    assert np.all(res.points_C[:, 1] < -15.0)
    # pixels project back to themselves through the rig's own model
    uv, _, _ = RIG.project(res.points_C)
    np.testing.assert_allclose(uv, res.pixels, atol=1e-9)
    u, v = res.pixels.T
    np.testing.assert_allclose(RIG.reproject(u, v, res.disparity[v.astype(int), u.astype(int)]), res.points_C,
                               atol=1e-9)


def test_thinning_budget_and_seed(tilted_plane):
    left, right, _ = tilted_plane
    res = stereo_points(left, right, RIG, StereoConfig(max_points=0))
    assert res.n_points == int(np.ceil(res.n_valid / 30))  # the paper's 1/30
    capped = stereo_points(left, right, RIG, StereoConfig(max_points=500, seed=3))
    again = stereo_points(left, right, RIG, StereoConfig(max_points=500, seed=3))
    assert capped.n_points == 500
    np.testing.assert_array_equal(capped.points_C, again.points_C)
    every = stereo_points(left, right, RIG, StereoConfig(thin_fraction=1.0, max_points=0))
    assert every.n_points == every.n_valid == int(every.valid.sum())


def test_roi_matches_full_frame_inside(tilted_plane):
    left, right, depth = tilted_plane
    # no thinning: the sub-pixel refinement runs on the kept pixels, and random thinning
    # keeps different pixels of a full frame and of a crop
    every = StereoConfig(thin_fraction=1.0, max_points=0)
    full = stereo_points(left, right, RIG, every)
    roi = (200, 150, 420, 330)
    part = stereo_points(left, right, RIG, every, roi=roi)
    inside = np.zeros(depth.shape, bool)
    inside[150:330, 200:420] = True
    assert not (part.valid & ~inside).any()
    # the sub-pixel gate looks at BM's disparities within LOCK_WINDOW of a pixel: a crop sees fewer
    # of them near its border, so the refined values agree away from it, BM's everywhere inside
    h = LOCK_WINDOW // 2
    core = np.zeros(depth.shape, bool)
    core[150 + h:330 - h, 200 + h:420 - h] = True
    same = np.isclose(part.disparity[core], full.disparity[core])
    assert same.mean() > 0.99
    bm_only = dataclasses.replace(every, subpixel_refine=False)
    bm_full, bm_part = stereo_points(left, right, RIG, bm_only), stereo_points(left, right, RIG, bm_only, roi=roi)
    assert np.isclose(bm_part.disparity[inside], bm_full.disparity[inside]).mean() > 0.99
    assert stereo_points(left, right, RIG, StereoConfig(), roi=(700, 0, 800, 10)).n_points == 0
    # tiny ROIs at the corners (crops smaller than BM's window and search range) still work
    for corner in [(620, 470, 640, 480), (-10, -10, 5, 5), (0, 300, 30, 301), (300, 0, 301, 3)]:
        res = stereo_points(left, right, RIG, StereoConfig(), roi=corner)
        u0, v0, u1, v1 = corner
        assert np.all((res.pixels >= [u0, v0]) & (res.pixels < [u1, v1]))


def test_lr_check_and_depth_gate_remove_outliers():
    # two planes: the near one occludes part of the far one (half-occluded strip, no true match)
    l1, r1, d1 = _textured_plane([0.0, 0.0, 18.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], half=(3.0, 2.0), seed=1)
    l2, r2, d2 = _textured_plane([-0.8, 0.0, 9.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], half=(0.5, 2.0), seed=2)
    near_l = np.isfinite(d2)
    _, _, d2r = _textured_plane([-0.8 - 0.4, 0.0, 9.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], half=(0.5, 2.0), seed=2)
    near_r = np.isfinite(d2r)  # the near plate as the right camera sees it (shifted by the baseline)
    left, right = np.where(near_l, l2, l1), np.where(near_r, r2, r1)
    depth = np.where(near_l, d2, d1)
    target = np.isfinite(depth)
    no_lr = stereo_points(left, right, RIG, StereoConfig(lr_max_diff=-1, median_ksize=0))
    with_lr = stereo_points(left, right, RIG, StereoConfig())
    assert _scores(with_lr, depth, target)[3] < 0.5 * _scores(no_lr, depth, target)[3]
    # the depth gate keeps only the far plate
    far = stereo_points(left, right, RIG, StereoConfig(z_min=12.0, thin_fraction=1.0, max_points=0))
    assert np.all(far.points_C[:, 1] < -12.0) and far.n_valid > 0


def test_black_and_textureless_images_give_zero_points():
    black = np.zeros((RIG.height, RIG.width), np.uint8)
    res = stereo_points(black, black, RIG)
    assert res.n_points == 0 and res.n_valid == 0 and res.points_C.shape == (0, 3)
    flat = np.full_like(black, 120)
    assert stereo_points(flat, flat, RIG).n_points == 0


def test_bad_images_raise_port_error_naming_the_size():
    good = np.zeros((RIG.height, RIG.width), np.uint8)
    with pytest.raises(PortError, match=r"img_left.*\(240, 320\).*640x480"):
        stereo_points(np.zeros((240, 320), np.uint8), good, RIG)
    with pytest.raises(PortError, match=r"img_right.*float32"):
        stereo_points(good, good.astype(np.float32), RIG)
    with pytest.raises(PortError, match=r"img_right.*\(480, 640, 3\)"):
        stereo_points(good, np.zeros((480, 640, 3), np.uint8), RIG)
    with pytest.raises(PortError, match="ndarray"):
        stereo_points(None, good, RIG)


def test_config_validation():
    with pytest.raises(ParameterError, match="window=16.*num_disparities=40"):
        StereoConfig(window=16, num_disparities=40)


def test_reproject_matches_disparity_formula():
    d = np.array([22.55, 10.0])
    p = reproject(np.array([RIG.cx, RIG.cx + 100]), np.array([RIG.cy, RIG.cy]), d, RIG)
    np.testing.assert_allclose(p[:, 2], RIG.fx * RIG.baseline / d)
    np.testing.assert_allclose(p[0, :2], [-RIG.baseline / 2, 0.0])  # the left optical axis


# --- rendered pairs (renderer.render): the paper's satellite at ~18 m ----------------------------

POSES = [  # (rotation vector of q_TC [rad], r_CT_C [m], sun_C)
    ([0.1, 0.2, -0.15], [0.2, -18.0, 0.3], [0.4, 1.0, 0.5]),
    ([0.0, 0.0, 0.0], [0.0, -18.7, 0.0], [0.2, 1.0, 0.3]),
    ([-0.2, 0.35, 0.1], [-0.5, -17.5, 0.6], [-0.5, 1.0, 0.2]),
]


@pytest.fixture(scope="module")
def rendered():
    render = pytest.importorskip("rpo.renderer.render")
    ren = render.Renderer()
    frames = []
    for rotvec, r, sun in POSES:
        q = Rotation.from_rotvec(rotvec).as_quat()
        frames.append((q, np.array(r), ren.render(np.array(r), q, np.array(sun) / np.linalg.norm(sun))))
    return ren, frames


def test_rendered_pairs_against_ground_truth_depth(rendered):
    _, frames = rendered
    for _, _, fr in frames:
        res = stereo_points(fr.left, fr.right, RIG, StereoConfig())
        valid, med, p95, bad = _scores(res, fr.depth, fr.mask)
        # the brief's bounds (measured on these: ~0.95 / 0.03 m / 0.1 m / 0.1 %)
        assert valid >= 0.7 and med <= 0.1 and p95 <= 0.5 and bad <= 0.05, (valid, med, p95, bad)
        assert (res.valid & ~fr.mask).sum() < 0.005 * fr.mask.sum()  # no points in the sky
        assert 500 <= res.n_points <= 2000


def test_rendered_pairs_with_predicted_roi(rendered):
    ren, frames = rendered
    fsm = FrontSurfaceModel(ren.target, 20000)
    for q, r, fr in frames:
        roi = fsm.visible(q, r + 0.3, RIG, 10).roi  # a slightly wrong prediction
        res = stereo_points(fr.left, fr.right, RIG, StereoConfig(), roi=roi)
        valid, med, p95, bad = _scores(res, fr.depth, fr.mask)
        assert valid >= 0.7 and med <= 0.1 and p95 <= 0.5 and bad <= 0.05, (valid, med, p95, bad)
