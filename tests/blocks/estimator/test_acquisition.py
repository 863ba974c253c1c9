"""Global acquisition: pose from no trusted prior, ambiguity, rate from two attitudes.

Against ground truth: rendered pairs of the default target at random
attitudes (the renderer's pose is the truth), a box whose 180 deg symmetry
makes every view ambiguous, and the torque-free propagation for the rate.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.acquisition import Acquisition, AcquisitionConfig, _slide, hypotheses
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.estimator.fusion import rate_from_fix
from rpo.blocks.estimator.icp import IcpConfig
from rpo.blocks.estimator.models import propagate_attitude
from rpo.blocks.frames import angle_between, dcm
from rpo.blocks.imagecodec import encode_image
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.render import Renderer

SUN_C = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])
R_TRUE = np.array([0.3, -18.0, 0.2])
PRIOR_Q, PRIOR_R = np.array([0.0, 0.0, 0.0, 1.0]), np.array([1.5, -16.0, -1.0])  # 2.5 m off, any attitude
N_POSES = 8


@pytest.fixture(scope="module")
def pipeline():
    return VisionEstimatorBlock().pipeline


@pytest.fixture(scope="module")
def acquired(pipeline):
    """(true q_TC, measurement) of acquisitions from random attitudes (seeded)."""
    ren, out = Renderer(), []
    for k in range(N_POSES):
        q = Rotation.random(random_state=100 + k).as_quat()
        frame = ren.render(R_TRUE, q, SUN_C)
        out.append((q, pipeline.acquire(0.0, frame.left, frame.right, PRIOR_Q, PRIOR_R)))
    return out


def test_hypotheses_cover_so3_with_the_prior_first():
    q0 = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_quat()
    qs = hypotheses(q0)
    assert qs.shape == (60, 4) and np.degrees(angle_between(qs[0], q0)) < 1e-6
    # covering radius of the icosahedral group: 3000 random attitudes are all within 44 deg of a
    # hypothesis (measured 43.7 deg), inside the coarse ICP's basin on this target
    probes, H = Rotation.random(3000, random_state=1), Rotation.from_quat(qs)
    worst = max(min((p.inv() * H).magnitude()) for p in probes)
    assert np.degrees(worst) < 44.0, np.degrees(worst)


def test_acquisition_from_random_attitudes_is_right_or_ambiguous(acquired):
    ok = 0
    for q, m in acquired:
        att, pos = np.degrees(angle_between(m.q_TC, q)), np.linalg.norm(m.r_CT_C - R_TRUE)
        if m.ok:
            assert att <= 2.0 and pos <= 0.1, (att, pos, m.reason)  # never a confident wrong pose
            ok += 1
        else:
            assert m.reason.startswith("acquisition: ambiguous"), m.reason
        assert m.kind == "acquire"
    # measured 36/40 unambiguous on this scene (docs/blocks/estimator.md); 8 poses: at least 6
    assert ok >= 6, [m.reason for _, m in acquired]


def test_acquisition_cost_is_reported(acquired):
    # the bound itself (<= 2 s on 2 cores) is a bench figure; here: the stage is timed
    assert all(m.timings_ms["acquisition"] > 0 for _, m in acquired)


@pytest.fixture(scope="module")
def box_scene():
    """A 3 x 2 x 2 m box (a 90 or 180 deg turn about x_T gives the same view) seen at 15 m: noisy points."""
    box = trimesh.creation.box(extents=(3.0, 2.0, 2.0))
    rig = StereoRig()
    model = FrontSurfaceModel(box, 20000, seed=0)
    q = Rotation.from_euler("xyz", [0, 30, 20], degrees=True).as_quat()
    r = np.array([0.0, -15.0, 0.0])
    fs = model.visible(q, r, rig, 1500, seed=3)
    noise = np.random.default_rng(0).normal(0.0, 0.01, (fs.n_points, 3))
    return box, rig, model, q, r, r + fs.points_T @ dcm(q) + noise  # p_C = r + D_CT X_T


def test_symmetric_box_is_ambiguous_never_confident(box_scene):
    box, rig, model, q, r, points_C = box_scene
    acq = Acquisition(box, rig, IcpConfig(), model, AcquisitionConfig())
    res = acq.acquire(points_C, PRIOR_Q, r + [1.0, 1.0, 0.0])
    assert not res.ok and res.reason.startswith("ambiguous"), res.reason
    assert res.ratio < 1.5


def test_symmetry_twins_make_a_lone_box_pose_ambiguous(box_scene):
    # one refined pose only (n_refine=1): nothing competes with it unless its box twins are tried
    box, rig, model, q, r, points_C = box_scene
    lone = Acquisition(box, rig, IcpConfig(), model, AcquisitionConfig(n_refine=1, n_twins=0))
    assert lone.acquire(points_C, PRIOR_Q, r + [1.0, 1.0, 0.0]).ok  # confident, though the box is symmetric
    res = Acquisition(box, rig, IcpConfig(), model, AcquisitionConfig(n_refine=1)).acquire(
        points_C, PRIOR_Q, r + [1.0, 1.0, 0.0])
    assert not res.ok and res.reason.startswith("ambiguous") and res.ratio < 1.5, res.reason


def test_slide_finds_the_position_of_a_partly_measured_surface():
    # points on one part of the visible model only (shadowed faces give none): the centroid match is
    # off by the centroid of the missing part, the translation-only steps are not
    pipeline = VisionEstimatorBlock().pipeline
    q, r = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_quat(), np.array([0.2, -7.0, 0.1])
    fs = pipeline.acquisition.coarse.visible(q, r, pipeline.rig, 300, both_cameras=False)
    half = fs.points_T[fs.points_T[:, 0] < np.median(fs.points_T[:, 0])]
    points_C = r + half @ dcm(q)
    r0 = points_C.mean(axis=0) - dcm(q).T @ fs.points_T.mean(axis=0)
    assert np.linalg.norm(r0 - r) > 0.3
    # each step removes part of the offset (the acquisition takes 5: 1.22 -> 0.96 m here, then the
    # coarse ICP); run on, the steps reach the true position (measured 2e-16 m after 20)
    assert np.linalg.norm(_slide(points_C, fs, q, r0, 5) - r) < 0.85 * np.linalg.norm(r0 - r)
    assert np.linalg.norm(_slide(points_C, fs, q, r0, 30) - r) < 0.01


@pytest.fixture(scope="module")
def acquired_close(pipeline):
    """(true q_TC, true r_CT_C, measurement) at 6-8 m: the target overflows the field of view."""
    ren, out = Renderer(), []
    for k in range(N_POSES):
        rng = np.random.default_rng(200 + k)
        r = np.array([0.0, -rng.uniform(6.0, 8.0), 0.0])
        q = Rotation.random(random_state=300 + k).as_quat()
        frame = ren.render(r, q, SUN_C)
        prior_r = r + rng.normal(0.0, 1.5, 3)  # metres off
        out.append((q, r, pipeline.acquire(0.0, frame.left, frame.right, PRIOR_Q, prior_r)))
    return out


def test_close_range_acquisition_is_right_or_ambiguous(acquired_close):
    ok = 0
    for q, r, m in acquired_close:
        att, pos = np.degrees(angle_between(m.q_TC, q)), np.linalg.norm(m.r_CT_C - r)
        if m.ok:
            assert att <= 2.0 and pos <= 0.15, (att, pos, m.reason)  # never a confident wrong pose
            ok += 1
        else:
            assert m.reason.startswith("acquisition: ambiguous"), m.reason
    # the bus fills the view and looks alike turned about its axes: many views are honestly ambiguous
    # (26 of 40 rendered 6-10 m views right, 0 wrong; docs/blocks/vision.md); 8 poses: at least 3
    assert ok >= 3, [m.reason for _, _, m in acquired_close]


@pytest.mark.parametrize("omega_deg", [[10.0, -10.0, 10.0], [1.0, -0.5, 0.8], [0.0, 12.0, 0.0]])
def test_rate_from_two_attitudes_matches_the_torque_free_motion(omega_deg):
    I_T = np.diag([1300.0, 1700.0, 2000.0])
    q1, w1 = Rotation.random(random_state=4).as_quat(), np.radians(omega_deg)
    q2, w2 = propagate_attitude(q1, w1, I_T, 5.0)  # the independent reference: Euler's equations, RK4
    est = rate_from_fix(q1, q2, 5.0, I_T)
    np.testing.assert_allclose(est, w2, atol=1e-6)  # noise-free attitudes: the solve's own tolerance
    if omega_deg[0] == 10.0:  # off a principal axis the body rate changes: a finite difference would miss it
        assert np.linalg.norm(w2 - w1) > 1e-3


def test_block_acquires_from_a_prior_wrong_by_120_deg():
    q = Rotation.from_euler("xyz", [20, -30, 40], degrees=True).as_quat()
    frame = Renderer().render(R_TRUE, q, SUN_C)
    prior = {"q_TC0": (Rotation.from_euler("z", 120, degrees=True) * Rotation.from_quat(q)).as_quat(),
             "r_CT_C0": R_TRUE + [1.5, 2.0, -1.0]}
    u = dict(img_left=encode_image(frame.left), img_right=encode_image(frame.right), frame_count=1, t_capture=0.0, q_CI=PRIOR_Q,
             omega_gyro_C=np.zeros(3), F_C=np.zeros(3), q_HI=PRIOR_Q)
    est = VisionEstimatorBlock(prior)
    y = est.initialize(0.0, u)
    # tracking at once and valid; not yet labelled reliable: nothing has checked the fix
    assert y["track_state"] == 2 and y["est_valid"] and not y["meas_reliable"]
    assert np.degrees(angle_between(y["q_TC_est"], q)) <= 2.0 and np.linalg.norm(y["r_CT_C_est"] - R_TRUE) <= 0.1
    est.step(0.0, 0.5, u)  # the same pair: nothing new
    y = est.step(0.5, 0.5, {**u, "frame_count": 2, "t_capture": 0.5})  # the target at rest: the same view
    assert y["track_state"] == 2 and y["meas_reliable"], est.last_classification
    # the paper's tracking from the same prior cannot find it: the ICP guard refuses, nothing is valid
    y = VisionEstimatorBlock({**prior, "acquisition": False}).initialize(0.0, u)
    assert y["track_state"] == 1 and not y["est_valid"]


def test_reach_lets_a_symmetric_box_be_acquired_near_the_last_fix(box_scene):
    # the box's twins (turned 90 or 180 deg about x_T) score as well as the truth: over SO(3) the
    # view is ambiguous; a target that cannot have turned that far since its last fix has no twin
    box, rig, model, q, r, points_C = box_scene
    acq = Acquisition(box, rig, IcpConfig(), model, AcquisitionConfig())
    prior = (Rotation.from_euler("z", 25, degrees=True) * Rotation.from_quat(q)).as_quat()  # the prediction
    assert not acq.acquire(points_C, prior, r + [1.0, 1.0, 0.0]).ok  # the whole of SO(3): ambiguous
    res = acq.acquire(points_C, prior, r + [1.0, 1.0, 0.0], within_deg=45.0)
    assert res.ok and np.degrees(angle_between(res.q_TC, q)) <= 1.0, res.reason
    # a reach that leaves the truth out gives nothing outside it, never the truth's twin
    far = (Rotation.from_euler("z", 120, degrees=True) * Rotation.from_quat(q)).as_quat()
    res = acq.acquire(points_C, far, r + [1.0, 1.0, 0.0], within_deg=30.0)
    assert not res.ok or np.degrees(angle_between(res.q_TC, far)) <= 30.0
