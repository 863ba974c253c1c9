"""Scenario A in plain Python: dynamics + camera + estimator, tumbling target.

The chaser holds station 18.7 m along-track (a CW equilibrium), turning with
{H} so that its boresight -Y_C stays on the target; the target tumbles at
about 1 deg/s. Images every 5 s for 100 s; the estimator steps at 0.5 s.

Timing follows the multi-rate master: the camera steps at t = 0, 5, 10, ...
with the pose at t, reports ``t_capture = t`` and its outputs are visible
from ``t + 5`` (so the estimator always fuses 5 s old images, at their
capture time, through its history).
"""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.models import mean_motion
from rpo.blocks.frames import angle_between
from rpo.renderer.block import CameraBlock

ALT = 500e3
OMEGA_T0 = np.array([0.008, -0.010, 0.012])  # rad/s, |omega| = 1.0 deg/s
I_T = [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0]
STEP, IMAGE, STOP = 0.5, 5.0, 100.0


def _run():
    n = mean_motion(ALT)
    dyn = DynamicsBlock({"altitude_m": ALT, "r_TC_H0": [0.0, 18.7, 0.0], "omega_IT_T0": OMEGA_T0, "I_T": I_T,
                         "omega_IC_C0": [0.0, 0.0, n], "sun_H0": [0.3, 1.0, 0.4]})
    cam = CameraBlock()
    est = VisionEstimatorBlock({"altitude_m": ALT, "I_T": I_T, "r_CT_C0": [0.0, -18.7, 0.0],
                                "q_TC0": [0.0, 0.0, 0.0, 1.0]})
    zero = {"F_C": np.zeros(3), "T_C": np.zeros(3)}
    yd = dyn.initialize(0.0, zero)

    def cam_in(y):
        return {"r_CT_C": y["r_CT_C"], "q_TC": y["q_TC"], "sun_C": y["sun_C"]}

    def est_in(c, y):
        return {"img_left": c["img_left"], "img_right": c["img_right"], "frame_count": c["frame_count"],
                "t_capture": c["t_capture"], "q_CI": y["q_CI"], "q_HI": y["q_HI"],
                "omega_gyro_C": y["omega_gyro_C"], "F_C": np.zeros(3)}

    visible = cam.initialize(0.0, cam_in(yd))
    ye = est.initialize(0.0, est_in(visible, yd))
    log, classes = [], []
    k_image = int(round(IMAGE / STEP))
    for k in range(int(round(STOP / STEP))):
        t = k * STEP
        if k % k_image == 0:
            # the camera's step over [t, t + 5] renders the pose at t; visible from t + 5
            next_visible = cam.step(t, IMAGE, cam_in(yd))
        u = est_in(visible, yd)
        images_before = est.images
        ye = est.step(t, STEP, u)
        if est.images > images_before:
            classes.append((visible["t_capture"], ye["meas_reliable"], est.last_classification))
        yd = dyn.step(t, STEP, zero)
        if (k + 1) % k_image == 0:
            visible = next_visible
        log.append((t + STEP, np.linalg.norm(ye["r_CT_C_est"] - yd["r_CT_C"]),
                    np.degrees(angle_between(ye["q_TC_est"], yd["q_TC"])), ye["est_valid"],
                    np.linalg.norm(ye["omega_IT_T_est"] - yd["omega_IT_T"]),
                    np.linalg.norm(ye["v_TC_C_est"] - yd["v_TC_C"]), np.linalg.norm(yd["v_TC_C"])))
    return np.array(log, dtype=float), classes


@pytest.fixture(scope="module")
def scenario():
    return _run()


def test_scenario_a_converges_within_limits(scenario):
    log, classes = scenario
    t, e_r, e_att, valid, e_w, e_v, v = log.T
    # Convergence: images arrive 5 s after capture (camera timing), so the pairs
    # captured at 0, 5, 10 and 15 s are fused by t = 20 s; the first two fix the
    # rate (paper Fig. 8), the next ones bring its error below 0.05 deg/s. Before
    # that, 10 s predictions with the first rate estimate reach ~2 deg.
    after = t > 20.0
    assert np.max(e_att[after]) <= 2.0, f"attitude error up to {np.max(e_att[after]):.2f} deg after 20 s"
    assert np.max(e_r[after]) <= 0.2, f"position error up to {np.max(e_r[after]):.3f} m after 20 s"
    assert np.all(valid[after] == 1.0)
    assert np.median(e_w[after]) < np.deg2rad(0.1)  # rate to better than 0.1 deg/s
    # v_TC_C is the inertial derivative: ~n * 18.7 m = 0.02 m/s while holding station in {H}
    assert np.median(v) > 0.015 and np.median(e_v[after]) < 0.003


def test_scenario_a_classifies_every_image(scenario):
    _, classes = scenario
    # the pair of the camera's initialisation at t = 0 is fused in est.initialize (the
    # camera's first step keeps it); its steps at t = 5, ..., 90 reach the estimator 5 s
    # later, within 100 s
    assert [c[0] for c in classes] == [5.0 * k for k in range(1, 19)]
    reliable = [c for c in classes if c[1]]
    assert len(reliable) >= 17, classes
