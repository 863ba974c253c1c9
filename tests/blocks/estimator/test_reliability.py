"""Classification, chi-square gating, re-initialisation and latency replay
(on synthetic measurements, no images)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.estimator.fusion import Fusion, FusionConfig
from rpo.blocks.estimator.measurement import ImageMeasurement
from rpo.blocks.estimator.reliability import (ReliabilityConfig, classify_fit, classify_gate, classify_icp, gate_threshold,
                                              is_trusted)

REL = ReliabilityConfig(min_points=100, max_residual=0.2, gate_probability=0.999)
Q_TC = Rotation.from_euler("xyz", [10, -20, 5], degrees=True).as_quat()
R_CT = np.array([0.0, -18.7, 0.0])
Q_CI = Rotation.from_euler("xyz", [30, 40, -60], degrees=True).as_quat()
Q_HI = Rotation.from_euler("xyz", [-10, 70, 20], degrees=True).as_quat()


def _config(**kw) -> FusionConfig:
    args = dict(n=mean_motion(R_E + 500e3), m_C=3.59, I_T=np.diag([1300.0, 1700.0, 2000.0]), q_acc=1e-6, q_alpha=1e-8,
                R_r_C=0.05**2 * np.eye(3), R_att=0.015**2 * np.eye(3), v_TC_H0=np.zeros(3),
                omega_IT_T0=np.zeros(3), sigma_v0=0.05, sigma_omega0=0.05, reliability=REL, max_rejections=3)
    args.update(kw)
    return FusionConfig(**args)


def _meas(t, r=R_CT, q=Q_TC, ok=True, reason="ok"):
    return ImageMeasurement(t, ok, reason, np.asarray(r, float), np.asarray(q, float), 500, 1000, 8, 0.05)


def test_gate_threshold_is_chi2_quantile():
    # chi2(3) 99.9 % point, from tables: 16.266
    assert gate_threshold(0.999, 3) == pytest.approx(16.266, abs=1e-3)
    assert gate_threshold(0.95, 3) == pytest.approx(chi2.ppf(0.95, 3))


@pytest.mark.parametrize("args, reliable, reason", [
    ((True, "converged", 500, 0.05), True, "ok"),
    ((False, "too few measured points: 3 < min_points=10", 3, float("nan")), False, "icp: too few"),
    ((True, "converged", 99, 0.05), False, "icp used 99 points"),
    ((True, "converged", 500, 0.25), False, "icp residual"),
    ((True, "converged", 500, float("nan")), False, "icp residual"),
])
def test_classify_icp(args, reliable, reason):
    c = classify_icp(*args, REL)
    assert c.reliable is reliable and c.reason.startswith(reason)


def test_classify_gate_names_the_filter():
    lim = gate_threshold(0.999)
    assert classify_gate(lim * 0.99, lim * 0.99, REL).reliable
    assert classify_gate(lim * 1.01, 0.0, REL).reason.startswith("position gate")
    assert classify_gate(0.0, lim * 1.01, REL).reason.startswith("attitude gate")
    assert not classify_gate(float("nan"), 0.0, REL).reliable


def _fusion(t0=0.0, **kw):
    f = Fusion(_config(**kw))
    f.start(t0)
    f.set_inputs(Q_CI, Q_HI, np.zeros(3))
    return f


def test_initialisation_from_first_measurement_frames():
    f = _fusion()
    assert f.fuse(_meas(0.0)).reliable and f.initialized
    out = f.outputs()
    # r_CT_C = -D_CH r_TC_H, q_TI = q_TC (x) q_CI: outputs map back exactly
    np.testing.assert_allclose(out["r_CT_C_est"], R_CT, atol=1e-12)
    np.testing.assert_allclose(Rotation.from_quat(out["q_TC_est"]).as_matrix(),
                               Rotation.from_quat(Q_TC).as_matrix(), atol=1e-12)
    # stated initial covariance: R in {C} for position, R_att for attitude
    np.testing.assert_allclose(out["P_diag"][:3], 0.05**2, rtol=1e-9)
    np.testing.assert_allclose(out["P_diag"][6:9], 0.015**2, rtol=1e-9)
    np.testing.assert_allclose(out["P_diag"][9:], 0.05**2, rtol=1e-9)


def test_unreliable_measurement_is_not_fused():
    f = _fusion()
    f.fuse(_meas(0.0))
    f.advance(0.0, 1.0)
    before = f.outputs()
    verdict = f.fuse(_meas(1.0, r=R_CT + 0.1, ok=False, reason="no stereo points"))
    assert not verdict.reliable and verdict.reason == "no stereo points"
    for k, v in f.outputs().items():
        np.testing.assert_array_equal(v, before[k])


def test_outlier_gated_then_reinitialised_after_max_rejections():
    f = _fusion()
    f.fuse(_meas(0.0))
    far = R_CT + np.array([2.0, 0.0, 0.0])  # 40 sigma off
    reasons = []
    for k in range(1, 4):
        f.advance(k - 1.0, 1.0)
        reasons.append(f.fuse(_meas(float(k), r=far)))
        if k < 3:
            assert np.linalg.norm(f.outputs()["r_CT_C_est"] - R_CT) < 0.1  # still on the old track
    assert [r.reliable for r in reasons] == [False, False, True]
    assert reasons[0].reason.startswith("position gate") and "re-initialised" in reasons[2].reason
    np.testing.assert_allclose(f.outputs()["r_CT_C_est"], far, atol=1e-9)
    assert not reasons[2].labelled  # the new track is unchecked until a tracking fix confirms it
    # an attitude outlier (20 deg) is caught by the attitude gate
    f.advance(3.0, 1.0)
    q_far = (Rotation.from_rotvec([0.35, 0.0, 0.0]) * Rotation.from_quat(Q_TC)).as_quat()
    assert f.fuse(_meas(4.0, r=far, q=q_far)).reason.startswith("attitude gate")


def test_delayed_fusion_equals_immediate_fusion():
    # fusing at t_capture after the fact (history replay) must give the same
    # state as fusing when the image was taken: the latency path is exact
    thrust = np.array([0.01, -0.02, 0.005])
    a, b = _fusion(), _fusion()
    for f in (a, b):
        f.set_inputs(Q_CI, Q_HI, thrust)
        f.fuse(_meas(0.0))
    q2 = (Rotation.from_rotvec([0.01, -0.02, 0.015]) * Rotation.from_quat(Q_TC)).as_quat()
    pending = _meas(2.0, r=R_CT + [0.02, 0.01, -0.03], q=q2)
    for k in range(40):  # 0.1 s steps to t = 4 s, image captured at t = 2 s
        t = 0.1 * k
        q_CI = (Rotation.from_rotvec([0.0, 0.0, 0.01 * t]) * Rotation.from_quat(Q_CI)).as_quat()
        for f in (a, b):
            f.set_inputs(q_CI, Q_HI, thrust)  # the block's order: inputs, fuse, advance
        if k == 20:
            assert a.fuse(pending).reliable
        if k == 35:
            assert b.fuse(pending).reliable  # released 1.5 s late
        for f in (a, b):
            f.advance(t, 0.1)
    oa, ob = a.outputs(), b.outputs()
    for k in oa:
        np.testing.assert_allclose(ob[k], oa[k], rtol=1e-9, atol=1e-12)
    assert b.fuse(_meas(-40.0)).reason.startswith("stale")


# -- the reliability label: the estimate after a fusion is trusted within 5 deg ----------------
SIGMA_TRUST = np.radians(5.0) / np.sqrt(chi2.ppf(0.995, 3))  # [rad] largest trusted std: 1.40 deg


@pytest.mark.parametrize("scale, trusted", [(0.99, True), (1.01, False)])
def test_trusted_at_the_chi2_bound_of_the_largest_axis(scale, trusted):
    # one axis at the bound decides, whatever the others
    P = np.diag([(scale * SIGMA_TRUST) ** 2, (0.1 * SIGMA_TRUST) ** 2, (0.5 * SIGMA_TRUST) ** 2])
    R = Rotation.from_euler("xyz", [30, 10, -50], degrees=True).as_matrix()
    assert is_trusted(R @ P @ R.T, REL) is trusted
    assert not is_trusted(np.full((3, 3), np.nan), REL)


def test_a_trusted_estimate_is_over_5_deg_off_at_most_half_a_percent_of_the_time():
    # independent check of the bound: errors drawn from the covariance itself
    P = np.diag([0.99 * SIGMA_TRUST, 0.9 * SIGMA_TRUST, 0.8 * SIGMA_TRUST]) ** 2
    assert is_trusted(P, REL)
    e = np.random.default_rng(2).multivariate_normal(np.zeros(3), P, 200_000)
    assert np.mean(np.degrees(np.linalg.norm(e, axis=1)) > 5.0) <= 0.005


def test_initialisation_at_35_m_is_fused_but_not_labelled():
    # the range law's noise at 35 m is 3.5 deg per axis: the first fix alone cannot be trusted
    far = _fusion(sigma_r_K=np.array([0.05, 0.05, 0.10]), D_KC=np.eye(3))
    v = far.fuse(_meas(0.0, r=[0.0, -35.0, 0.0]))
    assert v.reliable and v.initialised and not v.labelled and far.initialized
    near = _fusion(sigma_r_K=np.array([0.05, 0.05, 0.10]), D_KC=np.eye(3))
    first = near.fuse(_meas(0.0))  # 18.7 m: 0.86 deg per axis, within the bound, but not yet checked
    assert first.reliable and first.trusted is False and not first.labelled
    near.advance(0.0, 5.0)
    assert near.fuse(_meas(5.0)).labelled  # a tracking fix through the innovation gate confirms it


def _converged_at_35m(R_att):
    """A filter that fused 12 error-free fits at 35 m, 5 s apart, target at rest."""
    f = _fusion()
    for k in range(12):
        v = f.fuse(ImageMeasurement(5.0 * k, True, "ok", np.array([0.0, -35.0, 0.0]), Q_TC, 500, 1000, 8, 0.15,
                                    R_att=R_att))
        assert v.reliable
        for j in range(10):
            f.advance(5.0 * k + 0.5 * j, 0.5)
    return f


def test_a_fit_20_deg_off_is_refused_by_the_gate_at_35_m():
    R_att = np.radians(2.6) ** 2 * np.eye(3)  # the Hessian covariance of a typical 35 m fit
    f = _converged_at_35m(R_att)
    wrong = (Rotation.from_rotvec(np.radians([0.0, 20.0, 0.0])) * Rotation.from_quat(Q_TC)).as_quat()
    v = f.fuse(ImageMeasurement(60.0, True, "ok", np.array([0.0, -35.0, 0.0]), wrong, 500, 1000, 8, 0.15,
                                R_att=R_att))
    assert not v.reliable and not v.labelled and v.reason.startswith("attitude gate")


def test_a_fit_5_deg_off_at_35_m_is_fused_with_its_noise_and_the_estimate_stays_trusted():
    # 5 deg is 2 sigma of a 35 m fit: the gate passes it, the converged filter gives it a small gain
    R_att = np.radians(2.6) ** 2 * np.eye(3)
    f = _converged_at_35m(R_att)
    off = (Rotation.from_rotvec(np.radians([0.0, 5.0, 0.0])) * Rotation.from_quat(Q_TC)).as_quat()
    v = f.fuse(ImageMeasurement(60.0, True, "ok", np.array([0.0, -35.0, 0.0]), off, 500, 1000, 8, 0.15,
                                R_att=R_att))
    assert v.reliable and v.labelled
    est = f.outputs()["q_TC_est"]  # back through the same held q_CI as the measurement
    err = np.degrees((Rotation.from_quat(est) * Rotation.from_quat(Q_TC).inv()).magnitude())
    assert err <= 1.5, err


def test_the_fit_covariance_is_floored_at_the_configured_noise():
    f = _fusion()
    tiny = np.radians(0.1) ** 2 * np.eye(3)
    m = ImageMeasurement(0.0, True, "ok", R_CT, Q_TC, 500, 1000, 8, 0.05, R_att=tiny)
    np.testing.assert_allclose(f.cfg.R_att_for(m), 0.015**2 * np.eye(3), rtol=1e-12)
    big = np.diag([0.03, 0.01, 0.02]) ** 2
    m = ImageMeasurement(0.0, True, "ok", R_CT, Q_TC, 500, 1000, 8, 0.05, R_att=big)
    np.testing.assert_allclose(f.cfg.R_att_for(m), np.diag([0.03, 0.015, 0.02]) ** 2, rtol=1e-12)


def _covariance(sd_deg):
    """A fit covariance [rad^2] with standard deviations ``sd_deg`` along random axes."""
    V = Rotation.from_rotvec([0.3, -0.7, 0.2]).as_matrix()
    return (V * np.radians(sd_deg) ** 2) @ V.T


def test_a_fit_that_leaves_a_rotation_unobservable_is_refused():
    rel = ReliabilityConfig(max_fit_sigma_deg=8.0)
    assert classify_fit(_covariance([0.5, 2.0, 7.9]), rel, 10.0).reliable
    v = classify_fit(_covariance([0.5, 2.0, 8.1]), rel, 10.0)  # one poorly seen axis is enough
    assert not v.reliable and v.reason.startswith("fit unobservable") and "8.1" in v.reason
    # the limit grows as range^2 beyond 20 m, the stereo depth noise: 32 deg at 40 m
    assert rel.fit_sigma_limit(40.0) == pytest.approx(32.0) and rel.fit_sigma_limit(12.0) == 8.0
    assert classify_fit(_covariance([3.0, 5.0, 31.0]), rel, 40.0).reliable
    assert not classify_fit(_covariance([3.0, 5.0, 33.0]), rel, 40.0).reliable
    # no covariance computed: nothing to judge; a non-finite one is refused
    assert classify_fit(None, rel, 10.0).reliable
    assert not classify_fit(np.full((3, 3), np.nan), rel, 10.0).reliable
    with pytest.raises(ValueError, match="max_fit_sigma_deg"):
        ReliabilityConfig(max_fit_sigma_deg=0.0)


def test_turn_since_fix_bounds_the_targets_reach_from_the_prediction():
    f = _fusion(omega_IT_T0=np.radians([3.0, 0.0, 4.0]))  # a 5 deg/s rate guess
    assert f.turn_since_fix(5.0, 0.3) is None  # no fix yet
    f.fuse(_meas(0.0))
    f.advance(0.0, 0.5)
    # the truth may differ from the guess by the largest rate plus the guess itself, for 7 s
    assert f.turn_since_fix(7.0, 0.3) == pytest.approx((0.3 + np.radians(5.0)) * 7.0, rel=1e-4)
    assert f.turn_since_fix(-1.0, 0.3) is None  # before the fix


def test_reinitialisation_after_rejections_keeps_the_running_rate():
    """Issue 11: three position outliers restart the pose, not the tumble rate the filter had."""
    f = _fusion()
    f.fuse(_meas(0.0))
    omega = np.array([0.02, -0.12, 0.05])  # [rad/s], as a rate check would have set it
    f.att.omega_IT_T = omega.copy()
    f.pos.x[3:] = [0.001, -0.002, 0.0005]
    v_before = f.pos.x[3:].copy()
    far = R_CT + np.array([2.0, 0.0, 0.0])
    for k in range(1, 4):
        f.advance(k - 1.0, 1.0)
        verdict = f.fuse(_meas(float(k), r=far))
    assert "re-initialised" in verdict.reason and verdict.initialised
    # the kept rate is the one carried over the 3 s by Euler's torque-free equations (independent
    # reference: solve_ivp), not the guess (zero)
    from scipy.integrate import solve_ivp

    I = np.array([1300.0, 1700.0, 2000.0])
    euler = solve_ivp(lambda t, w: -np.cross(w, I * w) / I, (0.0, 3.0), omega, rtol=1e-11, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(f.att.omega_IT_T, euler, rtol=0, atol=1e-6)
    assert np.linalg.norm(f.pos.x[3:] - v_before) < 1e-3
    assert f.fix is not None and f.fix[0] == 3.0  # the next image still checks the rate


def test_a_reinitialisation_lets_the_next_images_correct_a_wrong_velocity():
    """An envelope run at 9.8 m: a converged 0.13 m/s velocity error, kept over every re-acquisition with
    its converged variance, moved each prediction 0.65 m in 5 s; every image was gated out and each
    re-acquisition lost the track again. The kept velocity now has at least its initial variance."""
    f = _fusion()
    f.fuse(_meas(0.0))
    f.pos.x[3:] = [0.13, 0.0, 0.0]  # wrong: the target is at rest in {H}
    f.pos.P[3:, 3:] = 1e-8 * np.eye(3)  # and confident
    for k in range(1, 4):  # three images at rest, each farther from the drifting prediction: re-initialised
        f.advance(5.0 * (k - 1), 5.0)
        verdict = f.fuse(_meas(5.0 * k))
    assert "re-initialised" in verdict.reason
    assert np.all(np.diag(f.pos.P[3:, 3:]) >= 0.05**2 - 1e-15)  # sigma_v0 of the config
    f.advance(15.0, 5.0)
    verdict = f.fuse(_meas(20.0))  # 0.65 m from the prediction: within the widened gate, fused
    assert verdict.reliable and not verdict.initialised
    assert np.linalg.norm(f.pos.x[3:]) < 0.065  # the image corrected half the velocity error at once
