"""Stereo rig geometry against hand-computed references: pinhole projection, mounting, LOS."""

import math

import cv2
import numpy as np
import pytest

from rpo.blocks.errors import ParameterError
from rpo.blocks.scene.rig import D_KC, R_LOS_C, StereoRig


def test_intrinsics_from_hfov():
    rig = StereoRig()
    # 320 px / tan(17.5 deg) = 1014.9 px
    assert rig.fx == pytest.approx(320.0 / math.tan(math.radians(17.5)))
    assert rig.fx == pytest.approx(1014.9, abs=0.1)
    assert (rig.cx, rig.cy) == (319.5, 239.5)
    np.testing.assert_allclose(rig.K, [[rig.fx, 0, 319.5], [0, rig.fx, 239.5], [0, 0, 1]])


def test_mounting_boresight_is_minus_Y_C():
    np.testing.assert_allclose(D_KC @ R_LOS_C, [0, 0, 1])
    np.testing.assert_allclose(D_KC @ np.array([-1.0, 0, 0]), [1, 0, 0])  # image right = -X_C
    np.testing.assert_allclose(D_KC @ np.array([0, 0, -1.0]), [0, 1, 0])  # image down = -Z_C
    assert np.linalg.det(D_KC) == pytest.approx(1.0)


def test_project_point_on_boresight_and_disparity():
    rig = StereoRig()
    uv_l, uv_r, z = rig.project(np.array([0.0, -18.0, 0.0]))
    assert z[0] == pytest.approx(18.0)
    d = rig.fx * rig.baseline / 18.0  # ~22.6 px
    np.testing.assert_allclose(uv_l[0], [rig.cx + d / 2, rig.cy])
    np.testing.assert_allclose(uv_r[0], [rig.cx - d / 2, rig.cy])
    assert d == pytest.approx(22.55, abs=0.05)


def test_project_off_axis_point_by_hand():
    rig = StereoRig(width=800, height=600, hfov_deg=50.0, baseline=0.5)
    # point at x_K = +1 (i.e. -X_C), y_K = -2 (i.e. +Z_C), z_K = 10
    uv_l, uv_r, z = rig.project(np.array([[-1.0, -10.0, 2.0]]))
    f = 400.0 / math.tan(math.radians(25.0))
    np.testing.assert_allclose(uv_l[0], [399.5 + f * 1.25 / 10, 299.5 - f * 0.2])
    np.testing.assert_allclose(uv_r[0], [399.5 + f * 0.75 / 10, 299.5 - f * 0.2])


def test_behind_camera_gives_nan_and_negative_depth():
    uv_l, _, z = StereoRig().project(np.array([[0.0, 5.0, 0.0]]))
    assert z[0] < 0 and np.all(np.isnan(uv_l))


def test_q_matrix_matches_cv2_reproject_and_reproject():
    rig = StereoRig()
    rng = np.random.default_rng(0)
    pts_C = np.column_stack([rng.uniform(-3, 3, 20), rng.uniform(-25, -12, 20), rng.uniform(-3, 3, 20)])
    uv_l, uv_r, _ = rig.project(pts_C)
    disp = uv_l[:, 0] - uv_r[:, 0]
    # cv2.reprojectImageTo3D on a sparse image: place each disparity at its (rounded) pixel,
    # after moving the point to that exact pixel via reproject (so no rounding error)
    u, v = np.round(uv_l[:, 0]).astype(int), np.round(uv_l[:, 1]).astype(int)
    dimg = np.zeros((rig.height, rig.width), np.float32)
    dimg[v, u] = disp
    xyz_L = cv2.reprojectImageTo3D(dimg, rig.Q.astype(np.float32))[v, u]
    expect = rig.reproject(u, v, disp)
    np.testing.assert_allclose(rig.left_camera_to_C(xyz_L), expect, rtol=1e-5, atol=1e-4)
    # reproject inverts project exactly
    np.testing.assert_allclose(rig.reproject(uv_l[:, 0], uv_l[:, 1], disp), pts_C, atol=1e-9)


@pytest.mark.parametrize("kw", [dict(hfov_deg=0.0), dict(hfov_deg=-10.0), dict(hfov_deg=180.0),
                                dict(baseline=0.0), dict(baseline=-0.4), dict(width=1)])
def test_bad_parameters_raise(kw):
    with pytest.raises(ParameterError):
        StereoRig(**kw)


def test_line_of_sight_is_the_optical_axis():
    # the LOS is -Y_C (docs/conventions.md) and is z_K seen in {C}: D_KC^T e_z
    np.testing.assert_array_equal(R_LOS_C, [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(D_KC.T @ np.array([0.0, 0.0, 1.0]), R_LOS_C)
    assert np.linalg.norm(R_LOS_C) == 1.0
    # a point on the LOS projects onto the principal point of a camera at the rig centre (mid-disparity)
    rig = StereoRig()
    uv_l, uv_r, z = rig.project(12.0 * R_LOS_C)
    np.testing.assert_allclose(0.5 * (uv_l[0] + uv_r[0]), [rig.cx, rig.cy])
    assert z[0] == pytest.approx(12.0)


def test_mounting_constants_are_read_only():
    with pytest.raises(ValueError):
        R_LOS_C[1] = 1.0
    with pytest.raises(ValueError):
        D_KC[0, 0] = 1.0


def test_controller_uses_the_rig_line_of_sight():
    from rpo.blocks.controller import block

    assert block.R_LOS_C is R_LOS_C


def test_project_matches_pinhole_formula_for_random_points():
    # u = fx x / z + cx, v = fy y / z + cy in each camera frame, x_K = -x_C, y_K = -z_C, z_K = -y_C
    rig = StereoRig(width=1024, height=768, hfov_deg=40.0, baseline=0.3)
    rng = np.random.default_rng(4)
    p_C = np.column_stack([rng.uniform(-2, 2, 50), rng.uniform(-30, -5, 50), rng.uniform(-2, 2, 50)])
    f = 512.0 / math.tan(math.radians(20.0))
    x, y, z = -p_C[:, 0], -p_C[:, 2], -p_C[:, 1]
    uv_l, uv_r, depth = rig.project(p_C)
    np.testing.assert_allclose(depth, z)
    np.testing.assert_allclose(uv_l, np.column_stack([f * (x + 0.15) / z + 511.5, f * y / z + 383.5]), rtol=1e-12)
    np.testing.assert_allclose(uv_r, np.column_stack([f * (x - 0.15) / z + 511.5, f * y / z + 383.5]), rtol=1e-12)


def test_left_rays_pass_through_their_pixels_at_every_depth():
    rig = StereoRig()
    rng = np.random.default_rng(4)
    u, v = rng.uniform(0, rig.width, 50), rng.uniform(0, rig.height, 50)
    o_C, k_C = rig.left_rays_C(u, v)
    np.testing.assert_allclose(o_C, rig.left_camera_to_C(np.zeros(3)), atol=1e-15)  # the left optical centre
    for z in (2.0, 18.0, 50.0):
        p = o_C + z * k_C
        uv_left, _, depth = rig.project(p)
        np.testing.assert_allclose(uv_left, np.column_stack([u, v]), atol=1e-9)
        np.testing.assert_allclose(depth, z, rtol=1e-12)  # unit depth along z_K, not unit length
        np.testing.assert_allclose(p, rig.reproject(u, v, np.full(u.size, rig.disparity(z))), atol=1e-9)
