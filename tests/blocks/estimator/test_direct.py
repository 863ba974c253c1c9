"""Direct model-based stereo refinement (blocks/estimator/direct.py) against ground truth.

The references: finite differences of the residuals on a pair whose right image is an exact
ramp (so linear interpolation is exact and the analytic Jacobian must match), and the
renderer's true pose for area-integrated pictures at 35 m.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator import direct
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.frames import dcm
from rpo.renderer.render import Renderer

Q = Rotation.from_rotvec([0.4, -0.9, 0.3]).as_quat()
SUN = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])
R35 = np.array([0.0, -35.0, 0.0])


@pytest.fixture(scope="module")
def pipeline():
    return VisionEstimatorBlock({"r_CT_C0": list(R35), "q_TC0": [0.0, 0.0, 0.0, 1.0]}).pipeline


def _error_deg(q, q_true):
    return float(np.degrees((Rotation.from_quat(q_true).inv() * Rotation.from_quat(q)).magnitude()))


def test_the_analytic_jacobian_is_the_residuals_derivative(pipeline):
    """On a ramp (R = 0.3 u + 0.1 v) the residual is linear in the disparity: finite differences match."""
    rig = pipeline.rig
    v, u = np.mgrid[0:rig.height, 0:rig.width]
    ramp = (0.3 * u + 0.1 * v).astype(np.float32)
    pair = direct._Pair(ramp, ramp, 0.0, 0, rig.height)
    D_CT = dcm(Q).T
    uu, vv, face = direct._pixels(pipeline.front, rig, D_CT, R35, 2)
    assert uu.size > 500
    views = direct._Views(pair, pipeline.front, rig, uu, vv, face)
    at = direct._Trial(views, D_CT, R35, 1.0, 0.0)
    res, J, ok = at.res, at.jacobian(views, R35, 1.0), at.ok

    def residuals(step):
        trial = direct._Trial(views, Rotation.from_rotvec(step[:3]).as_matrix() @ D_CT, R35 + step[3:], 1.0, 0.0)
        return trial.res, None, trial.ok

    for j, h in enumerate([1e-5] * 3 + [1e-4] * 3):
        step = np.zeros(6)
        step[j] = h
        (up, _, ok_up), (down, _, ok_down) = residuals(step), residuals(-step)
        both = ok & ok_up & ok_down
        fd = (up[both] - down[both]) / (2 * h)  # central: the depth is not linear in the pose
        np.testing.assert_allclose(fd, J[both, j], rtol=2e-3, atol=1e-6 * np.abs(J[both, j]).max())


def test_refinement_moves_a_35_m_fit_towards_the_truth(pipeline):
    frame = Renderer(samples=3).render(R35, Q, SUN)
    off = (Rotation.from_rotvec(np.radians(2.0) * np.array([0.6, 0.0, 0.8])) * Rotation.from_quat(Q)).as_quat()
    start_r = R35 + np.array([0.03, 0.05, -0.02])
    out = direct.refine_direct(frame.left, frame.right, pipeline.front, pipeline.rig, off, start_r)
    assert out.ok, out.reason
    assert _error_deg(off, Q) == pytest.approx(2.0, abs=1e-6)
    assert _error_deg(out.q_TC, Q) < 0.8
    assert np.linalg.norm(out.r_CT_C - R35) < np.linalg.norm(start_r - R35)


def test_the_rows_smoothed_are_the_whole_frames_to_the_bit():
    rng = np.random.default_rng(3)
    left, right = (rng.integers(0, 256, (480, 640)).astype(np.uint8) for _ in range(2))
    whole = direct._Pair(left, right, 1.0, 0, 480)
    for v0, v1 in ((0, 40), (200, 260), (470, 480)):
        part = direct._Pair(left, right, 1.0, v0, v1)
        v, u = np.mgrid[v0:v1, 0:638]
        for got, want in ((part.L, whole.L), (part.R, whole.R), (part.G, whole.G)):
            assert np.array_equal(got[v - part.row0, u], want[v, u])
        uu = u.ravel() + 0.37
        assert all(np.array_equal(a, b) for a, b in zip(part.right_at(uu, v.ravel()), whole.right_at(uu, v.ravel())))


def test_a_35_m_refinement_takes_few_ray_casts(pipeline, monkeypatch):
    """Each trial pose re-casts every pixel's ray: at the minimum the damping must give up in a few trials.

    (Growing it 4x a trial from 1e-3 took 12 trials to shrink a rejected 0.13 deg step below 0.006 deg.)
    """
    frame = Renderer(samples=3).render(R35, Q, SUN)
    off = (Rotation.from_rotvec(np.radians(1.5) * np.array([0.0, 0.6, 0.8])) * Rotation.from_quat(Q)).as_quat()
    calls = []
    first_faces = direct._first_faces
    monkeypatch.setattr(direct, "_first_faces", lambda *a: calls.append(1) or first_faces(*a))
    out = direct.refine_direct(frame.left, frame.right, pipeline.front, pipeline.rig, off, R35)
    assert out.ok and _error_deg(out.q_TC, Q) < 0.8
    assert len(calls) - 1 <= out.iterations + 4, (len(calls), out.iterations)  # - 1: choosing the pixels


def test_a_near_target_uses_at_most_max_pixels_spread_over_its_faces(pipeline):
    r = np.array([0.0, -18.7, 0.0])
    frame = Renderer().render(r, Q, SUN)
    off = (Rotation.from_rotvec(np.radians(1.0) * np.array([0.6, 0.8, 0.0])) * Rotation.from_quat(Q)).as_quat()
    every = direct._pixels(pipeline.front, pipeline.rig, dcm(off).T, r, 2)[0].size
    assert every > 2 * direct.DirectConfig().max_pixels  # the default cap applies at 18.7 m
    out = direct.refine_direct(frame.left, frame.right, pipeline.front, pipeline.rig, off, r)
    assert out.ok and out.n_pixels <= direct.DirectConfig().max_pixels
    assert _error_deg(out.q_TC, Q) < 0.3  # 1 deg off, refined on a third of the pixels


def test_too_few_pixels_and_too_far_a_move_keep_the_start(pipeline):
    frame = Renderer(samples=3).render(R35, Q, SUN)
    far = np.array([0.0, -500.0, 0.0])  # a few pixels at most
    out = direct.refine_direct(frame.left, frame.right, pipeline.front, pipeline.rig, Q, far)
    assert not out.ok and "pixels" in out.reason and np.array_equal(out.r_CT_C, far)
    tight = direct.DirectConfig(max_move_deg=1e-6)
    off = (Rotation.from_rotvec(np.radians(2.0) * np.array([0.0, 1.0, 0.0])) * Rotation.from_quat(Q)).as_quat()
    out = direct.refine_direct(frame.left, frame.right, pipeline.front, pipeline.rig, off, R35, tight)
    assert not out.ok and "moved" in out.reason and np.array_equal(out.q_TC, off)


def test_the_pipeline_refines_only_beyond_direct_range(pipeline):
    assert pipeline.direct_range == 21.0  # the default: beyond the main job's 17-20.6 m
    plain_pipeline = VisionEstimatorBlock({"r_CT_C0": list(R35), "q_TC0": [0.0, 0.0, 0.0, 1.0],
                                           "direct_range": 0.0}).pipeline
    far = Renderer(samples=3).render(R35, Q, SUN)
    plain, refined = (p.measure(0.0, far.left, far.right, Q, R35) for p in (plain_pipeline, pipeline))
    assert plain.ok and refined.ok
    assert _error_deg(refined.q_TC, Q) < _error_deg(plain.q_TC, Q)
    near_r = np.array([0.0, -18.0, 0.0])
    near = Renderer().render(near_r, Q, SUN)
    a, b = (p.measure(0.0, near.left, near.right, Q, near_r) for p in (plain_pipeline, pipeline))
    assert np.array_equal(a.q_TC, b.q_TC) and np.array_equal(a.r_CT_C, b.r_CT_C)


def test_an_untextured_pair_leaves_the_pose_and_never_raises(pipeline):
    """No gradient anywhere, so no pose direction is seen: 47 envelope runs raised LinAlgError here once."""
    flat = np.full((pipeline.rig.height, pipeline.rig.width), 90, np.uint8)
    out = direct.refine_direct(flat, flat, pipeline.front, pipeline.rig, Q, R35)
    assert _error_deg(out.q_TC, Q) < 1e-6 and np.allclose(out.r_CT_C, R35, atol=1e-9)
    black = np.zeros_like(flat)  # and the gain unseen too
    out = direct.refine_direct(black, black, pipeline.front, pipeline.rig, Q, R35)
    assert _error_deg(out.q_TC, Q) < 1e-6 and np.allclose(out.r_CT_C, R35, atol=1e-9)
