"""The stereo speed-ups (issue 13) give the same bits as the straightforward code they replaced.

Each fast path is compared with np.array_equal against a reference written
here the plain way: the whole-frame lock filter, the whole-image smoothing of
the sub-pixel step, and the whole ROI matched then gated and reprojected
point by point (the stereo code before the speed-up).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import PortError
from rpo.blocks.estimator import subpixel
from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.estimator.image_quality import check_glare, relative_config
from rpo.blocks.estimator.stereo import StereoConfig, disparity_map, reproject, stereo_points
from rpo.blocks.estimator.stereo_roi import crop_slices, disparities_for
from rpo.blocks.scene.rig import StereoRig

RIG = StereoRig()


def _whole_frame_band(left, right, sigma, dark, rows):
    # the sub-pixel step before the speed-up: both images smoothed whole
    return subpixel._smooth(left, sigma), subpixel._smooth(right, sigma), (left >= dark).astype(np.float32)


def _whole_frame_lock(disp, v, u, lock_window=subpixel.LOCK_WINDOW):
    return subpixel.locked_share(disp, lock_window)[v, u]


def _reference(left, right, rig, config, roi):
    """stereo_points as written before the speed-up: the whole ROI matched, every pixel reprojected."""
    check_glare(left, right, config.max_saturated)
    config = relative_config(left, config)
    disp = np.zeros(left.shape, np.float32)
    if roi is None:
        disp = disparity_map(left, right, config, refine=False)
    else:
        rows, cols, (v0, v1), (u0, u1) = crop_slices(roi, config, left.shape)
        crop = disparity_map(left[rows, cols], right[rows, cols], config, refine=False)
        disp[v0:v1, u0:u1] = crop[v0 - rows.start:v1 - rows.start, u0 - cols.start:u1 - cols.start]
    v, u = np.nonzero(disp > 0)
    p_K = reproject(u.astype(float), v.astype(float), disp[v, u].astype(float), rig)
    gate = (p_K[:, 2] >= config.z_min) & (p_K[:, 2] <= config.z_max)
    u, v, p_K = u[gate], v[gate], p_K[gate]
    valid = np.zeros(disp.shape, bool)
    valid[v, u] = True
    disp[~valid] = 0.0
    n_keep = min(int(np.ceil(u.size * config.thin_fraction)), config.max_points or u.size)
    if n_keep < u.size:
        idx = np.sort(np.random.default_rng(config.seed).choice(u.size, n_keep, replace=False))
        u, v, p_K = u[idx], v[idx], p_K[idx]
    if config.subpixel_refine and u.size:
        disp = subpixel.refine_disparity(left, right, disp, config.window, config.subpixel_sigma,
                                         dark=config.dark_threshold, pixels=(v, u))
        p_K = reproject(u.astype(float), v.astype(float), disp[v, u].astype(float), rig)
    return p_K @ np.asarray(rig.D_KC, float), np.column_stack((u, v)).astype(float), disp, valid


def _assert_same(fast, ref):
    for name, a, b in zip(("points_C", "pixels", "disparity", "valid"), (fast.points_C, fast.pixels,
                                                                        fast.disparity, fast.valid), ref):
        assert np.array_equal(a, b), f"{name} differs: {np.shape(a)} vs {np.shape(b)}"
    assert fast.n_valid == int(ref[3].sum())


@pytest.fixture(scope="module")
def rendered():
    """A sun-lit pair of the default target at 18.7 m and the ROI of a slightly-off prediction."""
    from rpo.renderer.render import Renderer

    ren = Renderer()
    q = Rotation.from_rotvec([0.3, -0.2, 0.4]).as_quat()
    r = np.array([0.2, -18.7, -0.1])
    sun = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])
    frame = ren.render(r, q, sun)
    roi = FrontSurfaceModel(ren.target, 20000).visible(q, r + [0.1, 0.1, -0.1], ren.rig, 200).roi
    return frame.left, frame.right, ren.rig, roi, disparities_for(16.5, ren.rig)


@pytest.fixture(scope="module")
def lit_patch():
    """A textured patch on black sky, much smaller than its ROI, at a whole-pixel disparity (BM locks)."""
    rng = np.random.default_rng(3)
    tex = cv2.GaussianBlur(rng.normal(size=(120, 160)).astype(np.float32), (0, 0), 1.2)
    tex = np.clip(128 + 50 * tex / tex.std(), 10, 255).astype(np.uint8)
    # sky noise below the dark gate: the pre-filters see it near the patch's edges
    left = rng.integers(0, 4, (RIG.height, RIG.width)).astype(np.uint8)
    right = rng.integers(0, 4, (RIG.height, RIG.width)).astype(np.uint8)
    left[200:320, 300:460] = tex
    right[200:320, 283:443] = tex  # 17 px: about 9.9 m at the default rig
    return left, right


CONFIGS = {"default": {}, "log prefilter": dict(prefilter="log"), "log energy mask": dict(log_energy_min=5.0),
           "absolute gates": dict(relative_gates=False), "no sub-pixel": dict(subpixel_refine=False),
           "every point": dict(thin_fraction=1.0, max_points=0)}


@pytest.mark.parametrize("name", sorted(CONFIGS))
@pytest.mark.parametrize("whole_image", [False, True], ids=["roi", "whole image"])
def test_rendered_pair_matches_the_plain_code(rendered, name, whole_image, monkeypatch):
    left, right, rig, roi, n_disp = rendered
    config = StereoConfig(num_disparities=n_disp, **CONFIGS[name])
    roi = None if whole_image else roi
    fast = stereo_points(left, right, rig, config, roi=roi)
    assert fast.n_points > 100  # the comparison is about a real surface
    monkeypatch.setattr(subpixel, "_band", _whole_frame_band)
    monkeypatch.setattr(subpixel, "locked_share_at", _whole_frame_lock)
    _assert_same(fast, _reference(left, right, rig, config, roi))


@pytest.mark.parametrize("name", ["default", "log prefilter", "log energy mask"])
@pytest.mark.parametrize("roi", [(100, 80, 600, 440), (0, 0, 640, 480), (290, 190, 470, 330), None])
def test_small_lit_patch_in_a_large_roi_matches_the_plain_code(lit_patch, roi, name, monkeypatch):
    left, right = lit_patch
    config = StereoConfig(num_disparities=32, thin_fraction=0.2, **CONFIGS[name])
    fast = stereo_points(left, right, RIG, config, roi=roi)
    assert fast.n_points > 100
    # BM locks on a whole-pixel shift: the sub-pixel gate is open, the refinement runs
    assert np.count_nonzero(fast.disparity[fast.valid] % 1.0) > 0
    monkeypatch.setattr(subpixel, "_band", _whole_frame_band)
    monkeypatch.setattr(subpixel, "locked_share_at", _whole_frame_lock)
    _assert_same(fast, _reference(left, right, RIG, config, roi))


def test_nothing_lit_in_the_roi_gives_no_points_like_the_plain_code(lit_patch):
    left, right = lit_patch
    fast = stereo_points(left, right, RIG, StereoConfig(num_disparities=32), roi=(10, 10, 200, 150))
    ref = _reference(left, right, RIG, dataclasses.replace(StereoConfig(num_disparities=32)), (10, 10, 200, 150))
    _assert_same(fast, ref)
    assert fast.n_points == 0


@pytest.mark.parametrize("lock_window", [129, 17])
def test_locked_share_at_pixels_equals_the_full_frame_filter(lock_window):
    rng = np.random.default_rng(1)
    disp = (rng.integers(0, 16 * 40, size=(120, 150)) / 16.0).astype(np.float32)
    disp[rng.random(disp.shape) < 0.3] = 0.0  # invalid pixels
    disp[40:80, 50:120] = np.round(disp[40:80, 50:120])  # a locked patch
    v = np.concatenate([rng.integers(0, 120, 300), [0, 119, 0, 119]])
    u = np.concatenate([rng.integers(0, 150, 300), [0, 149, 149, 0]])
    fast = subpixel.locked_share_at(disp, v, u, lock_window)
    assert np.array_equal(fast, subpixel.locked_share(disp, lock_window)[v, u])
    assert np.ptp(fast) > 0.1  # the locked patch and chance (3/16) both seen


def test_locked_share_at_on_arbitrary_float32_equals_the_float64_filter():
    # float32 arithmetic in the fast path: any float32 map, not only BM's 1/16 px steps,
    # including fractions at the tolerance's float32 neighbours and large values
    rng = np.random.default_rng(3)
    tol = subpixel._LOCK_TOL
    edge = np.array([tol, np.nextafter(np.float32(tol), 1), np.nextafter(np.float32(tol), 0), 0.5, 1 / 16], np.float32)
    disp = (rng.integers(0, 60, size=(90, 110)) + rng.choice(edge, size=(90, 110))).astype(np.float32)
    big = rng.random(disp.shape) < 0.2
    disp[big] = rng.uniform(0, 1e7, size=int(big.sum())).astype(np.float32)
    disp[rng.random(disp.shape) < 0.3] = 0.0
    v, u = rng.integers(0, 90, 400), rng.integers(0, 110, 400)
    for window in (17, 31):
        fast = subpixel.locked_share_at(disp, v, u, window)
        assert np.array_equal(fast, subpixel.locked_share(disp, window)[v, u])
        assert np.ptp(fast) > 0.05


def test_refinement_with_the_smoothed_band_equals_whole_image_smoothing(lit_patch, monkeypatch):
    left, _ = lit_patch
    # the right view 16.6 px to the left of the left one: BM's 17 px is refined towards 16.6
    right = cv2.warpAffine(left, np.float32([[1, 0, -16.6], [0, 1, 0]]), left.shape[::-1], flags=cv2.INTER_LINEAR)
    shift = np.zeros(left.shape, np.float32)
    shift[205:315, 305:455] = 17.0
    rng = np.random.default_rng(2)
    v, u = np.nonzero(shift)
    inner = (v >= 230) & (v < 290)  # the band's edge rows lie in the texture, not the sky
    v, u = v[inner], u[inner]
    pick = rng.choice(v.size, 400, replace=False)
    pixels = (v[pick], u[pick])
    fast = subpixel.refine_disparity(left, right, shift, 17, 1.0, dark=8, pixels=pixels, gate=None)
    monkeypatch.setattr(subpixel, "_band", _whole_frame_band)
    ref = subpixel.refine_disparity(left, right, shift, 17, 1.0, dark=8, pixels=pixels, gate=None)
    assert np.array_equal(fast, ref)
    assert np.median(np.abs(fast[pixels] - 16.6)) < 0.1  # the refinement did move the values


class _InTurn:
    """The mirrored search run at once on the caller's thread (the code before it went beside)."""

    def __init__(self, fn, *args):
        self._out = fn(*args)

    def result(self):
        return self._out


@pytest.mark.parametrize("refine", [False, True])
def test_mirrored_search_beside_gives_the_map_of_the_searches_in_turn(rendered, refine, monkeypatch):
    from rpo.blocks.estimator import stereo

    left, right, _, _, n_disp = rendered
    config = dataclasses.replace(StereoConfig(), num_disparities=n_disp)
    beside = disparity_map(left, right, config, refine=refine)
    monkeypatch.setattr(stereo, "Beside", _InTurn)
    in_turn = disparity_map(left, right, config, refine=refine)
    assert np.count_nonzero(beside) > 1000
    np.testing.assert_array_equal(beside, in_turn)
    # the left-right check is applied: without it more pixels survive
    unchecked = disparity_map(left, right, dataclasses.replace(config, lr_max_diff=-1), refine=refine)
    assert np.count_nonzero(unchecked) > np.count_nonzero(beside)


def test_an_error_of_the_search_beside_is_raised_in_the_caller():
    from rpo.blocks.estimator.beside import Beside

    def bad(x):
        raise PortError(f"broken search: {x}")

    with pytest.raises(PortError, match="broken search: 3"):
        Beside(bad, 3).result()
    assert Beside(lambda a, b: a + b, 2, 5).result() == 7


def _lr_by_the_definition(raw, raw_r_mirrored, invalid_level, max_diff):
    """The left-right check pixel by pixel: the right map's value at the nearest u - d agrees."""
    rows, cols = raw.shape
    ok = np.zeros(raw.shape, bool)
    for r in range(rows):
        for c in range(cols):
            d = int(raw[r, c])
            ur = c - int(np.floor(d / 16.0 + 0.5))  # nearest whole pixel, halves up
            if not 0 <= ur < cols:
                continue
            d_r = int(raw_r_mirrored[r, cols - 1 - ur])  # the mirrored map holds column x at cols - 1 - x
            ok[r, c] = d_r > invalid_level and abs(d - d_r) <= 16.0 * max_diff
    return ok


@pytest.mark.parametrize("max_diff", [0.0, 1.0, 1.5])
def test_lr_check_equals_the_definition_pixel_by_pixel(max_diff):
    from rpo.blocks.estimator.stereo import _lr_consistent

    rng = np.random.default_rng(3)
    invalid = -16
    # disparities up to 40 px in 1/16 px, a fifth invalid, so that u - d falls off both edges
    raw = rng.integers(0, 40 * 16, (23, 57)).astype(np.int16)
    raw_r = np.clip(raw[:, ::-1] + rng.integers(-40, 41, raw.shape), 0, None).astype(np.int16)
    raw[rng.random(raw.shape) < 0.2] = invalid
    raw_r[rng.random(raw.shape) < 0.2] = invalid
    got = _lr_consistent(raw, raw_r, invalid, max_diff)
    want = _lr_by_the_definition(raw, raw_r, invalid, max_diff)
    assert got.any() and not got.all()
    np.testing.assert_array_equal(got, want)


def test_depth_gate_keeps_the_raster_order_and_values_of_the_block():
    from rpo.blocks.estimator.stereo import _depth_gated

    rng = np.random.default_rng(4)
    block = (rng.integers(0, 60 * 16, (31, 45)) / 16.0).astype(np.float32)
    block[rng.random(block.shape) < 0.3] = 0.0
    config = dataclasses.replace(StereoConfig(), z_min=5.0, z_max=30.0)
    u, v, d = _depth_gated(block, (7, 11), RIG, config)
    want = [(c + 11, r + 7, float(block[r, c])) for r in range(block.shape[0]) for c in range(block.shape[1])
            if block[r, c] > 0 and 5.0 <= RIG.fx * RIG.baseline / float(block[r, c]) <= 30.0]
    assert 0 < len(want) < np.count_nonzero(block)
    assert list(zip(u.tolist(), v.tolist(), d.tolist())) == want
