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
from rpo.blocks.estimator.reliability import ReliabilityConfig, classify_gate, classify_icp, gate_threshold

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
