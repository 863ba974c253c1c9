"""Front-surface model: visible, unoccluded, and what a ray cast sees."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.front_surface import FrontSurfaceModel, front_surface
from rpo.blocks.frames import dcm
from rpo.blocks.scene import StereoRig, default_target

RIG = StereoRig()
Q_ID = np.array([0.0, 0.0, 0.0, 1.0])


def _camera_T(q_TC, r_CT_C, x_K):
    """Camera centre at x_K (in {K}) expressed in {T}: X_T = D_TC (p_C - r_CT_C)."""
    return dcm(q_TC) @ (RIG.D_KC.T @ np.asarray(x_K, float) - r_CT_C)


def _box_in_front_of_plane():
    """A 10 m square plate at y = 0 facing +Y_T, a 2 m cube 5 m in front of it."""
    plate = trimesh.creation.box(extents=(10.0, 0.1, 10.0), transform=trimesh.transformations.translation_matrix(
        [0.0, -0.05, 0.0]))
    cube = trimesh.creation.box(extents=(2.0, 2.0, 2.0), transform=trimesh.transformations.translation_matrix(
        [0.0, 6.0, 0.0]))
    return trimesh.util.concatenate([plate, cube])


def _first_hits(mesh, origin, dirs):
    """Brute-force Moller-Trumbore: nearest hit point of each ray (NaN if none).

    An independent reference for embree (every ray against every triangle).
    """
    tri = mesh.triangles  # (m, 3, 3)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    best = np.full(len(dirs), np.inf)
    for k in range(len(tri)):
        p = np.cross(dirs, e2[k])
        det = p @ e1[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = origin - tri[k, 0]
            a = (p @ s) * inv
            q = np.cross(s, e1[k])
            b = (dirs @ q) * inv
            t = (q @ e2[k]) * inv
        ok = (np.abs(det) > 1e-12) & (a >= 0) & (b >= 0) & (a + b <= 1) & (t > 0)
        best = np.where(ok & (t < best), t, best)
    hit = np.isfinite(best)
    return origin + dirs[hit] * best[hit, None]


def _segment_hits_box(a, b, lo, hi):
    """Slab test: does the segment a->b (rows) cross the axis-aligned box [lo, hi]?"""
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - a) / d, (hi - a) / d
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    return (tmax >= np.maximum(tmin, 0.0)) & (tmin <= 1.0)


def test_occluder_and_back_faces_removed():
    mesh = _box_in_front_of_plane()
    fsm = FrontSurfaceModel(mesh, 40000, seed=1)
    r = np.array([0.0, -20.0, 0.0])  # camera 20 m in front of the plate (chaser at +20 Y_T)
    fs = fsm.visible(Q_ID, r, RIG, n_points=3000, seed=2)
    assert fs.n_points == 3000
    X, N = fs.points_T, fs.normals_T
    for x_K in (RIG.left_centre_K, RIG.right_centre_K):
        c = _camera_T(Q_ID, r, x_K)
        assert np.all(np.einsum("ij,ij->i", N, X - c) < 0.0)  # only faces turned to the camera
        # no plate point may be hidden behind the cube (segment camera -> point crosses the cube)
        on_plate = X[:, 1] < 0.5
        hidden = _segment_hits_box(np.broadcast_to(c, X.shape)[on_plate], X[on_plate],
                                   np.array([-1.0, 5.0, -1.0]) + 1e-6, np.array([1.0, 7.0, 1.0]) - 1e-6)
        assert not hidden.any()
    # the cube's front face is seen, and the plate around the cube's shadow too
    assert np.sum(X[:, 1] > 6.9) > 50
    assert np.sum(X[:, 1] < 0.5) > 1000
    # the shadow region of the plate (|x|, |z| < 1.5 m) is empty
    assert not np.any((X[:, 1] < 0.5) & (np.abs(X[:, 0]) < 1.5) & (np.abs(X[:, 2]) < 1.5))


def test_matches_an_independent_ray_cast_of_the_image():
    """Every front-surface point is near a pixel-ray hit, and vice versa."""
    model = default_target()
    q = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_quat()
    r = np.array([0.5, -17.0, -0.8])
    fsm = FrontSurfaceModel(model, 60000, seed=3)
    fs = fsm.visible(q, r, RIG, n_points=8000, seed=0, both_cameras=False)
    # reference: a brute-force ray cast, one ray per 4th pixel of the left image
    step = 4
    u, v = np.meshgrid(np.arange(0, RIG.width, step, dtype=float), np.arange(0, RIG.height, step, dtype=float))
    d_K = np.stack([(u.ravel() - RIG.cx) / RIG.fx, (v.ravel() - RIG.cy) / RIG.fy, np.ones(u.size)], axis=1)
    d_T = d_K @ RIG.D_KC @ dcm(q).T  # {K} -> {C} -> {T}, row form
    c = _camera_T(q, r, RIG.left_centre_K)
    loc = _first_hits(model.mesh, c, d_T)
    assert len(loc) > 500
    spacing = step * np.linalg.norm(r) / RIG.fx * 2.0  # ray spacing on the surface, with slack for slant
    d_fs, _ = cKDTree(loc).query(fs.points_T)
    # front points lie on the seen surface (without the occlusion test: q99 ~ 0.38 m, max ~ 0.95 m)
    assert np.quantile(d_fs, 0.99) < spacing and d_fs.max() < 2 * spacing
    d_seen, _ = cKDTree(fs.points_T).query(loc)
    assert np.mean(d_seen < 2 * spacing) > 0.97  # and cover what the camera sees


def test_roi_holds_visible_points_and_empty_when_behind():
    model = default_target()
    fsm = FrontSurfaceModel(model, 20000)
    r = np.array([0.0, -18.0, 0.0])
    fs = fsm.visible(Q_ID, r, RIG, 500)
    u0, v0, u1, v1 = fs.roi
    uv, _, _ = RIG.project(fs.points_T @ dcm(Q_ID) + r)
    assert np.all((uv[:, 0] >= u0) & (uv[:, 0] < u1) & (uv[:, 1] >= v0) & (uv[:, 1] < v1))
    assert 0 < u0 < u1 < RIG.width and 0 < v0 < v1 < RIG.height
    behind = fsm.visible(Q_ID, -r, RIG, 500)  # target behind the rig
    assert behind.n_points == 0 and behind.roi is None
    assert behind.points_T.shape == (0, 3) and behind.normals_T.shape == (0, 3)


def test_convenience_function_and_seed_reproducible():
    model = default_target()
    r = np.array([0.0, -18.0, 0.0])
    a = front_surface(model, Q_ID, r, RIG, n_points=300, seed=5)
    b = front_surface(model, Q_ID, r, RIG, n_points=300, seed=5)
    np.testing.assert_array_equal(a.points_T, b.points_T)
    assert a.n_points == 300
    # the default view sees the +Y_T bus face (y = 1.25) and nothing of the -Y_T face
    assert np.any(np.isclose(a.points_T[:, 1], 1.25)) and not np.any(np.isclose(a.points_T[:, 1], -1.25))


@pytest.mark.parametrize("n", [0, 1])
def test_tiny_requests(n):
    fsm = FrontSurfaceModel(default_target(), 5000)
    fs = fsm.visible(Q_ID, np.array([0.0, -18.0, 0.0]), RIG, n)
    assert fs.n_points == n


def _visible_every_sample_tested(fsm, q_TC, r_CT_C, n_points, seed=0):
    """The front surface as first written: every sample through the view test, batches of 2 n."""
    D_TC = dcm(q_TC)
    centres = fsm._camera_centres_T(D_TC, r_CT_C, RIG, True)
    front = np.ones(len(fsm.points_T), bool)
    for c in centres:
        front &= fsm.normals_T @ c > fsm._nX
    cand = np.flatnonzero(front)
    cand = cand[fsm._in_view(fsm.points_T[cand], D_TC.T, r_CT_C, RIG, True)]
    cand = np.random.default_rng(seed).permutation(cand)
    chosen, n_have, start, batch = [], 0, 0, max(2 * n_points, 64)
    while n_have < n_points and start < len(cand):
        idx = cand[start:start + batch]
        ok = fsm._unoccluded(fsm.points_T[idx], centres)
        chosen.append(idx[ok][: n_points - n_have])
        n_have += len(chosen[-1])
        start += batch
    return np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, dtype=np.intp)


def test_the_view_shortcut_and_the_batches_choose_the_same_samples():
    # the shortcut (mesh vertices in view) and the batch sizes may save work, never change the choice:
    # whole views from 5 to 50 m, the target half out of the image, and more points wanted than visible
    fsm = FrontSurfaceModel(default_target())
    rng = np.random.default_rng(11)
    wholly, partly = 0, 0
    for k in range(40):
        q = Rotation.random(random_state=rng.integers(1 << 30)).as_quat()
        rng_m = rng.uniform(5.0, 50.0)
        lateral = rng.uniform(-0.45, 0.45, 2) * rng_m if k % 3 == 0 else np.zeros(2)
        r = np.array([lateral[0], -rng_m, lateral[1]])
        n = (1000, 300, 20000)[k % 3]
        fs = fsm.visible(q, r, RIG, n, seed=k)
        ref = _visible_every_sample_tested(fsm, q, r, n, seed=k)
        np.testing.assert_array_equal(fs.points_T, fsm.points_T[ref])
        np.testing.assert_array_equal(fs.normals_T, fsm.normals_T[ref])
        inside = fsm._wholly_in_view(dcm(q).T, r, RIG, True)
        wholly, partly = wholly + inside, partly + (not inside)
    assert wholly >= 10 and partly >= 5  # both paths were taken


def test_wholly_in_view_means_every_sample_passes_the_view_test():
    fsm = FrontSurfaceModel(default_target())
    for r in (np.array([0.0, -18.0, 0.0]), np.array([0.0, -6.0, 0.0]), np.array([7.0, -18.0, 0.0])):
        D_CT = np.eye(3)
        every = fsm._in_view(fsm.points_T, D_CT, r, RIG, True).all()
        assert fsm._wholly_in_view(D_CT, r, RIG, True) <= every  # never claims more than the samples show
    assert fsm._wholly_in_view(np.eye(3), np.array([0.0, -18.0, 0.0]), RIG, True)
    assert not fsm._wholly_in_view(np.eye(3), np.array([7.0, -18.0, 0.0]), RIG, True)  # off the edge
