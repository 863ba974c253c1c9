"""Rendered geometry against independent analytic references.

The reference for a silhouette centroid: project dense surface samples of a
convex box, keep the faces turned to the camera (they tile the silhouette
once) and weight each sample by its image-area density ``f^2 |n.p| / z^3``;
the weighted mean is the silhouette's area centroid, independent of the
rasteriser.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.frames import IDENTITY_Q, dcm
from rpo.blocks.scene import surfaces as surf
from rpo.blocks.scene.target import PartSpec, build_target, default_target
from rpo.renderer.render import Renderer, camera_pose

R_CT_C_18 = np.array([0.0, -18.0, 0.0])  # chaser at [0, 18, 0] in {T}, {C} aligned with {T}
SUN_C = np.array([0.3, 1.0, 0.5])

BUS_CORNER_T = np.array([1.5, 1.25, 1.0])  # +X, +Y (toward the camera), +Z corner of the bus


def _centroid(mask):
    rows, cols = np.nonzero(mask)
    return np.array([cols.mean(), rows.mean()])


def _reference_centroid(target, rig, r_CT_C, q_TC, cam, n=300_000):
    p_T, n_T = target.sample_points(n, seed=5)
    R, t = camera_pose(rig, r_CT_C, q_TC, cam)
    p, nn = p_T @ R.T + t, n_T @ R.T
    front = (nn * p).sum(axis=1) < 0
    w = np.abs((nn * p).sum(axis=1))[front] / p[front, 2] ** 3
    u = rig.fx * p[front, 0] / p[front, 2] + rig.cx
    v = rig.fy * p[front, 1] / p[front, 2] + rig.cy
    return np.array([np.average(u, weights=w), np.average(v, weights=w)])


@pytest.fixture(scope="module")
def marker():
    # a 0.3 m plate centred on the bus corner, facing the camera (~18 px at 16.75 m), turned
    # 30 deg about the line of sight so that its mask centroid resolves sub-pixel positions
    return build_target([PartSpec("marker", (0.3, 0.02, 0.3), tuple(BUS_CORNER_T), (0.0, np.radians(30.0), 0.0),
                                  surf.WHITE_MATTE)])


def test_bus_corner_projects_within_half_pixel(marker, renderer):
    r = Renderer(marker, backend="raster")
    f = r.render(R_CT_C_18, IDENTITY_Q, SUN_C)
    uv_l, uv_r, _ = renderer.rig.project(R_CT_C_18 + BUS_CORNER_T)  # {C} = {T} here
    np.testing.assert_allclose(_centroid(f.mask), uv_l[0], atol=0.5)
    np.testing.assert_allclose(_centroid(f.mask_right), uv_r[0], atol=0.5)
    # tighter against the area-weighted reference (sampling error only)
    np.testing.assert_allclose(_centroid(f.mask), _reference_centroid(marker, r.rig, R_CT_C_18, IDENTITY_Q, 0),
                               atol=0.1)


def test_bus_corner_on_mask_edge_of_full_target(frame18, renderer):
    # pixel centres just inside the corner are bus-face (depth 16.75 m), just outside are sky
    uv_l, _, z = renderer.rig.project(R_CT_C_18 + BUS_CORNER_T)
    u, v = uv_l[0]
    # the +X edge is at the image's left (image right = -X_C); +Z is up
    inside = (int(np.floor(v)) + 2, int(np.ceil(u)) + 2)
    outside = (int(np.floor(v)) - 2, int(np.ceil(u)) - 2)
    assert frame18.depth[inside] == pytest.approx(z[0], abs=1e-6)
    assert not frame18.mask[outside]


def test_depth_of_tilted_bus_face_is_analytic():
    target = default_target()
    r = Renderer(target)
    q_TC = Rotation.from_euler("zx", [20.0, -10.0], degrees=True).as_quat()
    f = r.render(R_CT_C_18, q_TC, SUN_C)
    # the +Y_T bus face plane y_T = 1.25 in the left camera frame
    R, t = camera_pose(r.rig, R_CT_C_18, q_TC, 0)
    n_cam = R @ np.array([0.0, 1.0, 0.0])
    c = n_cam @ (R @ np.array([0.0, 1.25, 0.0]) + t)
    rows, cols = np.mgrid[0:r.rig.height, 0:r.rig.width]
    d = np.stack([(cols - r.rig.cx) / r.rig.fx, (rows - r.rig.cy) / r.rig.fy, np.ones(cols.shape)], axis=-1)
    z = c / (d @ n_cam)
    p_T = (z[..., None] * d - t) @ R  # back to {T}
    on_face = (np.abs(p_T[..., 0]) < 1.4) & (np.abs(p_T[..., 2]) < 0.9) & (z > 0)
    assert on_face.sum() > 10_000
    np.testing.assert_allclose(f.depth[on_face], z[on_face], rtol=1e-9)


def test_marker_disparity_matches_f_b_over_z(marker):
    r = Renderer(marker)
    f = r.render(R_CT_C_18, IDENTITY_Q, SUN_C)
    shift = _centroid(f.mask)[0] - _centroid(f.mask_right)[0]
    z_gt = np.median(f.depth[f.mask])  # the plate faces the camera: constant depth
    assert z_gt == pytest.approx(18.0 - 1.25 - 0.01, abs=1e-6)
    assert np.all(np.abs(f.depth[f.mask] - z_gt) < 0.03)  # plate front face only (sides: 2 cm)
    assert shift == pytest.approx(r.rig.fx * r.rig.baseline / z_gt, abs=0.1)


def test_part_moves_as_predicted_when_target_rotates():
    paddle_only = build_target([p for p in default_target_parts() if p.name == "paddle"])
    r = Renderer(paddle_only)
    centroids, projected = [], []
    for angle in (0.0, 25.0):
        # target turned about its Z axis: D_TC = R_z(angle)
        q_TC = Rotation.from_euler("z", angle, degrees=True).as_quat()
        f = r.render(R_CT_C_18, q_TC, SUN_C)
        ref = _reference_centroid(paddle_only, r.rig, R_CT_C_18, q_TC, 0)
        np.testing.assert_allclose(_centroid(f.mask), ref, atol=0.5)
        centroids.append(_centroid(f.mask))
        # the rotated paddle centre moves the same way (up to the change of perspective bias)
        centre_C = R_CT_C_18 + dcm(q_TC).T @ paddle_only.part_centre("paddle")
        projected.append(r.rig.project(centre_C)[0][0])
    moved, predicted = centroids[1] - centroids[0], projected[1] - projected[0]
    assert abs(moved[0]) > 10.0  # not a vacuous test: the paddle really moved
    np.testing.assert_allclose(moved, predicted, atol=3.0)  # bias of the tilted 2x4 m plate: ~2 px


def default_target_parts():
    from rpo.blocks.scene.target import DEFAULT_PARTS
    return DEFAULT_PARTS
