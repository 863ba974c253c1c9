"""ICP and Horn's absolute orientation against known transforms."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError
from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.estimator.horn import horn_absolute_orientation
from rpo.blocks.estimator.icp import IcpConfig, icp
from rpo.blocks.estimator.registration import register
from rpo.blocks.frames import angle_between, dcm
from rpo.blocks.scene import StereoRig, default_target

icp_module = importlib.import_module("rpo.blocks.estimator.icp")  # the package re-exports icp(), the function
R_DEFAULT = np.array([0.0, -18.0, 0.0])  # chaser at [0, 18, 0] in {T}, {C} = {T}: target at -18 Y_C


def _to_C(X_T, q_TC, r_CT_C):
    """p_C = r_CT_C + D_CT X_T (the convention under test), row form."""
    return X_T @ dcm(q_TC) + r_CT_C  # X @ D_TC == (D_CT X)^T


def _perturbed(rng, q, r, deg, metres):
    axis = rng.normal(size=3)
    dq = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(deg))
    dr = rng.normal(size=3)
    return (Rotation.from_quat(q) * dq).as_quat(), r + dr / np.linalg.norm(dr) * metres


def test_horn_recovers_known_transform_and_matches_kabsch():
    rng = np.random.default_rng(1)
    y = rng.normal(size=(40, 3))
    R0 = Rotation.random(random_state=3).as_matrix()
    t0 = np.array([0.3, -18.0, 2.0])
    p = y @ R0.T + t0
    R, t = horn_absolute_orientation(y, p)
    np.testing.assert_allclose(R, R0, atol=1e-12)  # exact data: round-off only
    np.testing.assert_allclose(t, t0, atol=1e-12)
    # noisy, weighted: Horn's quaternion and scipy's Kabsch/SVD solve the same least squares
    w = rng.uniform(0.2, 2.0, size=40)
    pn = p + rng.normal(0.0, 0.05, p.shape)
    R, t = horn_absolute_orientation(y, pn, w)
    yc = y - w @ y / w.sum()
    pc = pn - w @ pn / w.sum()
    rot, _ = Rotation.align_vectors(pc, yc, weights=w)
    np.testing.assert_allclose(R, rot.as_matrix(), atol=1e-10)
    assert np.linalg.det(R) == pytest.approx(1.0)


@pytest.mark.parametrize("variant", ["point_to_point", "point_to_plane"])
def test_icp_exact_correspondences_recovers_transform(variant):
    box = trimesh.creation.box(extents=(3.0, 2.5, 2.0))
    X, face = trimesh.sample.sample_surface(box, 800, seed=2)
    N = box.face_normals[face]
    q_true = Rotation.from_rotvec([0.2, -0.1, 0.3]).as_quat()
    r_true = np.array([0.4, -18.0, 0.7])
    P = _to_C(X, q_true, r_true)
    q0, r0 = _perturbed(np.random.default_rng(4), q_true, r_true, 2.0, 0.05)
    cfg = IcpConfig(variant=variant, tolerance=1e-13, trim_fraction=0.0, max_iterations=200)
    res = icp(P, X, N, q0, r0, cfg)
    assert res.ok and res.converged, res.reason
    assert angle_between(res.q_TC, q_true) < 1e-9
    np.testing.assert_allclose(res.r_CT_C, r_true, atol=1e-9)
    assert res.residual < 1e-9
    assert res.q_TC[3] >= 0.0


@pytest.fixture(scope="module")
def scene():
    rig = StereoRig()
    model = default_target()
    return rig, FrontSurfaceModel(model, 30000, seed=0), FrontSurfaceModel(model, 60000, seed=9)


def _noisy_cloud(rng, truth_surface, rig, q, r, seed):
    """Visible surface samples at the true pose, stereo-like noise and outliers."""
    vis = truth_surface.visible(q, r, rig, 1000, seed=seed)
    P = _to_C(vis.points_T, q, r)
    P += rng.normal(0.0, 0.02, P.shape)
    # depth noise along the line of sight (the stereo error, ~0.04 m median at 18 m)
    los = P / np.linalg.norm(P, axis=1)[:, None]
    P += los * rng.normal(0.0, 0.06, (len(P), 1))
    n_out = len(P) // 20
    P[:n_out] += rng.normal(0.0, 1.5, (n_out, 3))  # mismatches sprayed around
    return P


@pytest.mark.parametrize("variant,passes", [("point_to_plane", 1), ("point_to_plane", 2), ("point_to_point", 2)])
def test_icp_converges_from_10deg_half_metre(scene, variant, passes):
    rig, surface, truth = scene
    rng = np.random.default_rng(11)
    # point-to-point creeps along flat faces: it needs a finer T_E to get there
    cfg = IcpConfig(variant=variant) if variant == "point_to_plane" else \
        IcpConfig(variant=variant, tolerance=1e-5, max_iterations=100)
    rot_err, pos_err = [], []
    for k in range(20):
        q_true = Rotation.from_rotvec(rng.normal(size=3) * 0.25).as_quat()
        r_true = R_DEFAULT + rng.normal(size=3) * 0.5
        P = _noisy_cloud(rng, truth, rig, q_true, r_true, seed=k)
        q0, r0 = _perturbed(rng, q_true, r_true, 10.0, 0.5)
        res, front = register(P, surface, rig, q0, r0, cfg, passes=passes)
        assert res.ok, res.reason
        assert front.n_points == 1000
        rot_err.append(np.degrees(angle_between(res.q_TC, q_true)))
        pos_err.append(np.linalg.norm(res.r_CT_C - r_true))
    # the brief's bounds: median <= 1 deg and <= 0.1 m over 20 poses
    assert np.median(rot_err) <= 1.0, rot_err
    assert np.median(pos_err) <= 0.1, pos_err


def test_icp_too_few_or_empty_points_fail_gracefully():
    X = np.random.default_rng(0).normal(size=(100, 3))
    q, r = np.array([0.0, 0.0, 0.0, 1.0]), R_DEFAULT
    for P in (np.zeros((0, 3)), np.array([]), X[:5] + r, np.full((20, 3), np.nan)):
        res = icp(P, X, None, q, r, IcpConfig(variant="point_to_point"))
        assert not res.ok and not res.converged
        assert "too few measured points" in res.reason
        np.testing.assert_allclose(res.r_CT_C, r)  # the initial pose comes back
    res = icp(X + r, X[:3], None, q, r, IcpConfig(variant="point_to_point"))
    assert not res.ok and "too few model points" in res.reason
    res = icp(X + r, X, None, q, r, IcpConfig(variant="point_to_plane"))
    assert not res.ok and "normals" in res.reason
    line = np.outer(np.linspace(0, 1, 50), [1.0, 0.0, 0.0]) + r
    res = icp(line, X, None, q, r, IcpConfig(variant="point_to_point"))
    assert not res.ok and "degenerate" in res.reason


def test_icp_divergence_guard():
    box = trimesh.creation.box(extents=(3.0, 2.5, 2.0))
    X, face = trimesh.sample.sample_surface(box, 500, seed=1)
    q_true = Rotation.from_rotvec([0.0, 0.0, 0.2]).as_quat()
    P = _to_C(X, q_true, R_DEFAULT)
    q0 = np.array([0.0, 0.0, 0.0, 1.0])
    # the true answer is 11.5 deg away; a 5 deg guard must call it a divergence
    res = icp(P, X, box.face_normals[face], q0, R_DEFAULT, IcpConfig(max_rotation_deg=5.0, max_translation=0.5))
    assert not res.ok and "diverged" in res.reason
    np.testing.assert_allclose(res.q_TC, q0)


def test_icp_config_validation_lists_problems():
    with pytest.raises(ParameterError, match="variant.*trim_fraction"):
        IcpConfig(variant="plane", trim_fraction=1.5)


@pytest.fixture(scope="module")
def rendered_cases():
    """20 rendered poses at ~18 m: truth, a 10 deg / 0.5 m wrong start, the stereo points."""
    render = pytest.importorskip("rpo.renderer.render")
    from rpo.blocks.estimator.stereo import StereoConfig, stereo_points

    ren = render.Renderer()
    rig = ren.rig
    surface = FrontSurfaceModel(ren.target, 30000)
    rng = np.random.default_rng(1)
    cases = []
    for k in range(20):
        q = Rotation.from_rotvec(rng.normal(size=3) * 0.25).as_quat()
        r = R_DEFAULT + rng.normal(size=3) * [0.6, 0.7, 0.6]
        sun = np.array([rng.normal() * 0.5, 1.0, rng.normal() * 0.5])
        fr = ren.render(r, q, sun / np.linalg.norm(sun), frame=k)
        q0, r0 = _perturbed(rng, q, r, 10.0, 0.5)
        st = stereo_points(fr.left, fr.right, rig, StereoConfig(), roi=surface.visible(q0, r0, rig, 10).roi)
        cases.append((q, r, q0, r0, st.points_C))
    return rig, surface, cases


def _rendered_errors(rendered_cases, variant, passes):
    rig, surface, cases = rendered_cases
    cfg = IcpConfig(variant=variant) if variant == "point_to_plane" else \
        IcpConfig(variant=variant, tolerance=1e-5, max_iterations=100)
    rot_err, pos_err = [], []
    for q, r, q0, r0, P in cases:
        res, _ = register(P, surface, rig, q0, r0, cfg, passes=passes)
        assert res.ok, res.reason
        rot_err.append(np.degrees(angle_between(res.q_TC, q)))
        pos_err.append(np.linalg.norm(res.r_CT_C - r))
    return np.array(rot_err), np.array(pos_err)


# the estimator's configuration (point-to-plane, front surface refreshed once) and the paper's
@pytest.mark.parametrize("variant,passes", [("point_to_plane", 2), ("point_to_point", 1)])
def test_icp_on_rendered_stereo_points(rendered_cases, variant, passes):
    rot_err, pos_err = _rendered_errors(rendered_cases, variant, passes)
    # measured (bench/bench_icp.py): medians 0.5-0.8 deg / 0.04-0.08 m, worst 2.2 deg / 0.28 m
    assert np.median(rot_err) <= 1.0 and np.median(pos_err) <= 0.1, (rot_err, pos_err)
    assert max(rot_err) <= 3.0 and max(pos_err) <= 0.4, (rot_err, pos_err)


def test_second_pass_removes_the_front_surface_local_minimum(rendered_cases):
    # why the estimator refreshes the front surface: from 10 deg / 0.5 m off, a single
    # point-to-plane pass matched against the surface visible at the wrong pose can stop
    # in a local minimum (one of the 20 cases at ~0.7 m); the second pass gets it out
    _, one = _rendered_errors(rendered_cases, "point_to_plane", 1)
    _, two = _rendered_errors(rendered_cases, "point_to_plane", 2)
    assert two.max() < one.max() and two.max() <= 0.4 and np.median(two) <= np.median(one) + 0.01


def _box_with_tail(rng, q_true, r_true, tail):
    """Box samples at a known pose with depth noise along the line of sight: Gaussian, plus a
    one-sided tail (0.1-0.2 m too far, inside ICP's gate) on ``tail`` of the points of the box's
    half at +x_C, as edge fattening biases one side of a view: it tilts a plain fit."""
    box = trimesh.creation.box(extents=(3.0, 2.5, 2.0))
    X, face = trimesh.sample.sample_surface(box, 1500, seed=5)
    N = box.face_normals[face]
    P = _to_C(X, q_true, r_true)
    front = np.einsum("ij,ij->i", N @ dcm(q_true), P) < 0.0  # faces turned to the camera: what stereo sees
    X, N, P = X[front], N[front], P[front]
    los = P / np.linalg.norm(P, axis=1)[:, None]
    depth = rng.normal(0.0, 0.02, len(P))
    bad = (P[:, 0] > r_true[0]) & (rng.random(len(P)) < tail)
    depth[bad] = rng.uniform(0.1, 0.2, bad.sum())
    return P + los * depth[:, None], X, N


@pytest.mark.parametrize("seed", [11, 13, 14])
def test_cauchy_weights_resist_the_heavy_tail_of_stereo_depth(seed):
    rng = np.random.default_rng(seed)
    q_true = Rotation.from_rotvec([0.3, 0.2, -0.4]).as_quat()
    r_true = np.array([0.3, -18.0, -0.2])
    P, X, N = _box_with_tail(rng, q_true, r_true, tail=0.2)
    q0, r0 = _perturbed(rng, q_true, r_true, 2.0, 0.05)
    errors = {}
    for k in (0.0, 2.385):
        res = icp(P, X, N, q0, r0, IcpConfig(robust_k=k, tolerance=1e-9, max_iterations=100))
        assert res.ok, res.reason
        errors[k] = np.degrees(angle_between(res.q_TC, q_true))
    # plain least squares is tilted by the one-sided tail; the weighted fit far less
    assert errors[0.0] > 0.1
    assert errors[2.385] < 0.35 * errors[0.0]


def test_cauchy_weights_change_nothing_on_exact_pairs():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(200, 3))
    n = rng.normal(size=(200, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    w_true, t_true = np.array([1e-3, -2e-3, 5e-4]), np.array([0.01, -0.02, 0.005])
    # planes through the points moved by the small motion: the linearised step recovers it exactly
    y = x + np.cross(w_true, x) + t_true
    plain = icp_module._plane_step(x, y, n, 0.0, 0.0)
    robust = icp_module._plane_step(x, y, n, 0.0, 2.385)
    np.testing.assert_allclose(plain[0], w_true, atol=1e-12)
    np.testing.assert_allclose(robust[0], w_true, atol=1e-12)
    np.testing.assert_allclose(robust[1], t_true, atol=1e-12)
    # a gross outlier on one pair: the weighted step moves far less from the truth
    y_bad = y.copy()
    y_bad[:10] += 0.5 * n[:10]
    err = [np.linalg.norm(icp_module._plane_step(x, y_bad, n, 0.0, k)[0] - w_true) for k in (0.0, 2.385)]
    assert err[1] < 0.2 * err[0]


@pytest.mark.parametrize("k", [-1.0, float("nan")])
def test_robust_k_must_be_zero_or_positive(k):
    with pytest.raises(ParameterError, match="robust_k"):
        IcpConfig(robust_k=k)


def test_the_row_cross_product_is_numpys_to_the_bit():
    from rpo.blocks.estimator.icp import _cross_into

    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(500, 3)) * 30.0, rng.normal(size=(500, 3))
    got = _cross_into(a, b, np.empty((500, 3)))
    np.testing.assert_array_equal(got.view(np.uint64), np.cross(a, b).view(np.uint64))
    wide = np.zeros((500, 6))
    _cross_into(a, b, wide[:, :3])  # a column block of a wider array, as the normal equations use it
    np.testing.assert_array_equal(wide[:, :3], np.cross(a, b))
    assert not wide[:, 3:].any()
