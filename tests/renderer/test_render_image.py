"""Rendered images: determinism, bad poses, shadows, stereo quality."""

import cv2
import numpy as np
import pytest

from rpo.blocks.errors import PortError
from rpo.blocks.frames import IDENTITY_Q
from rpo.blocks.scene import surfaces as surf
from rpo.blocks.scene.target import PartSpec, build_target, default_target
from rpo.renderer.render import Renderer

R_CT_C_18 = np.array([0.0, -18.0, 0.0])
SUN_C = np.array([0.3, 1.0, 0.5])


def test_deterministic_for_seed_and_frame(renderer, frame18):
    again = renderer.render(R_CT_C_18, IDENTITY_Q, SUN_C, frame=0)
    np.testing.assert_array_equal(again.left, frame18.left)
    np.testing.assert_array_equal(again.right, frame18.right)
    other = renderer.render(R_CT_C_18, IDENTITY_Q, SUN_C, frame=1)
    assert np.mean(other.left != frame18.left) > 0.3  # new noise per frame
    # the noise is read noise of ~1 DN: same scene, different frame differs by a few DN only
    assert np.abs(other.left.astype(int) - frame18.left).max() <= 8


def test_image_content(frame18):
    assert frame18.left.dtype == np.uint8 and frame18.left.shape == (480, 640)
    assert frame18.in_fov
    sky = ~frame18.mask
    assert np.isinf(frame18.depth[sky]).all() and np.isfinite(frame18.depth[frame18.mask]).all()
    assert frame18.left[sky].mean() < 1.0  # black background (read noise only)
    assert frame18.left[frame18.mask].mean() > 40.0  # a sunlit target
    assert 0.1 < frame18.mask.mean() < 0.4


@pytest.mark.parametrize("r_CT_C", [[0.0, 18.0, 0.0],      # behind the cameras
                                    [30.0, -18.0, 0.0],    # far outside the FOV, to the side
                                    [0.0, -1e5, 0.0]])     # sub-pixel far away
def test_target_not_visible_gives_black_image(renderer, r_CT_C):
    f = renderer.render(np.array(r_CT_C), IDENTITY_Q, SUN_C, frame=3)
    assert not f.in_fov
    assert f.left.max() <= 6 and f.right.max() <= 6  # read noise on black, never an error
    assert np.isinf(f.depth).all()


def test_bad_pose_inputs_raise(renderer):
    with pytest.raises(PortError, match="r_CT_C"):
        renderer.render(np.array([np.nan, 0, 0]), IDENTITY_Q, SUN_C)
    with pytest.raises(PortError, match="sun_C"):
        renderer.render(R_CT_C_18, IDENTITY_Q, np.array([np.nan, 1.0, 0.0]))
    # a zero Sun vector is an eclipse, not an error (test_camera_block)


def test_raster_and_rays_agree():
    target = default_target()
    q = np.array([0.1, 0.2, -0.05, 0.97])
    q /= np.linalg.norm(q)
    sun = np.array([0.8, 0.5, 0.6])  # oblique: the paddle and antenna cast shadows on the bus
    a = Renderer(target, backend="raster").render(R_CT_C_18, q, sun, frame=2)
    b = Renderer(target, backend="rays").render(R_CT_C_18, q, sun, frame=2)
    both = a.mask & b.mask
    assert np.mean(a.mask != b.mask) < 1e-3
    np.testing.assert_allclose(a.depth[both], b.depth[both], rtol=1e-5)
    # shading differs only where the shadow tests differ (shadow-map texels at shadow edges)
    differ = np.abs(a.left.astype(int) - b.left.astype(int)) > 2
    assert differ[both].mean() < 0.01


def test_self_shadow_of_a_plate():
    # back plate y = 0 (|x| <= 3); front plate y = 2 (|x| <= 1); sun 45 deg from +Y toward +X:
    # the front plate's shadow falls on x in [-3, -1] of the back plate
    parts = [PartSpec("back", (6.0, 0.05, 3.0), (0.0, 0.0, 0.0), material=surf.WHITE_MATTE),
             PartSpec("front", (2.0, 0.05, 3.0), (0.0, 2.0, 0.0), material=surf.WHITE_MATTE)]
    r = Renderer(build_target(parts))
    f = r.render(R_CT_C_18, IDENTITY_Q, np.array([1.0, 1.0, 0.0]))
    u_shadow = r.rig.project(R_CT_C_18 + [-2.0, 0.0, 0.0])[0][0].astype(int)
    u_lit = r.rig.project(R_CT_C_18 + [2.0, 0.0, 0.0])[0][0].astype(int)
    dark = f.left[u_shadow[1] - 5:u_shadow[1] + 5, u_shadow[0] - 5:u_shadow[0] + 5].mean()
    bright = f.left[u_lit[1] - 5:u_lit[1] + 5, u_lit[0] - 5:u_lit[0] + 5].mean()
    # ambient (Earth albedo 0.04) against sun at cos 45 deg: ratio ~ 0.04 / 0.7
    assert dark < 0.15 * bright and bright > 60


def test_stereo_bm_on_rendered_pair_at_18m(frame18, renderer):
    """StereoBM 17x17, XSOBEL prefilter, 48 disparities from 0: d ~ fb/z ~ 22.6 px at 18 m."""
    bm = cv2.StereoBM_create(numDisparities=48, blockSize=17)
    bm.setPreFilterType(cv2.STEREO_BM_PREFILTER_XSOBEL)
    disp = bm.compute(frame18.left, frame18.right).astype(np.float32) / 16.0
    valid = (disp > 0) & frame18.mask
    frac = valid.sum() / frame18.mask.sum()
    z = renderer.rig.fx * renderer.rig.baseline / disp[valid]
    err = np.abs(z - frame18.depth[valid])
    assert frac >= 0.70
    assert np.median(err) <= 0.1
