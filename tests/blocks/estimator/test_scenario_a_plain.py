"""Scenario A in plain Python: dynamics + camera + estimator, tumbling target.

The chaser holds station 18.7 m along-track (a CW equilibrium), turning with
{H} so that its boresight -Y_C stays on the target; the target tumbles at
about 1 deg/s. Images every 5 s for 100 s; the estimator steps at 0.5 s.

Run by the master's in-process adapter (no FMI), with the ``end-of-step``
algorithm: the camera steps at t = 0, 5, 10, ... with the pose at t, reports
``t_capture = t`` and its outputs are published when its step ends, at
``t + 5`` (so the estimator always fuses 5 s old images, at their capture
time, through its history); the estimator reads the dynamics at t.
"""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.frames import angle_between
from rpo.renderer.block import CameraBlock
from rpo.systems.master.inprocess import BlockSystem, simulate_blocks
from rpo.systems.master.observers import Observer
from rpo.systems.master.options import RunOptions
from rpo.systems.wiring import connect_vision

ALT = 500e3
OMEGA_T0 = np.array([0.008, -0.010, 0.012])  # rad/s, |omega| = 1.0 deg/s
I_T = [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0]
STEP, IMAGE, STOP = 0.5, 5.0, 100.0


class _Classifications(Observer):
    """(t_capture, reliable, classification) of every image pair the estimator fuses."""

    def __init__(self, est) -> None:
        self.est, self.images, self.seen = est, None, []

    def on_sample(self, t, row):
        if self.images is None:  # the first sample follows initialisation: count only what steps fuse
            self.images = self.est.images

    def on_step(self, component, t_end, view):
        # the block object itself is at hand: the adapter runs it in this process
        if component == "estimator" and self.est.images > self.images:
            self.images = self.est.images
            t_capture, reliable = view.get("t_capture", "meas_reliable")
            self.seen.append((t_capture, reliable, self.est.last_classification))


def _run():
    n = mean_motion(R_E + ALT)
    dyn = DynamicsBlock({"altitude_m": ALT, "r_TC_H0": [0.0, 18.7, 0.0], "omega_IT_T0": OMEGA_T0, "I_T": I_T,
                         "omega_IC_C0": [0.0, 0.0, n], "sun_H0": [0.3, 1.0, 0.4]})
    est = VisionEstimatorBlock({"altitude_m": ALT, "I_T": I_T, "r_CT_C0": [0.0, -18.7, 0.0],
                                "q_TC0": [0.0, 0.0, 0.0, 1.0]})
    s = BlockSystem("scenario_a_plain", base_step=STEP)
    s.add("dynamics", dyn, STEP)  # F_C, T_C unconnected: zero
    s.add("camera", CameraBlock(), IMAGE)
    s.add("estimator", est, STEP)
    connect_vision(s, applied_thrust=False)
    classes = _Classifications(est)
    record = ["estimator.r_CT_C_est", "estimator.q_TC_est", "estimator.est_valid", "estimator.omega_IT_T_est",
              "estimator.v_TC_C_est", "dynamics.r_CT_C", "dynamics.q_TC", "dynamics.omega_IT_T", "dynamics.v_TC_C"]
    r = simulate_blocks(s, RunOptions(stop_time=STOP, algorithm="end-of-step", record=record,
                                      observers=(classes,))).samples[1:]  # the steps' ends, t = 0.5 ... 100

    def v(name, size=3):
        return np.column_stack([r[f"{name}[{i}]"] for i in range(1, size + 1)])

    def err(a, b):  # row by row, as the scalar checks below were written
        return [np.linalg.norm(x - y) for x, y in zip(a, b)]

    log = np.column_stack([r["time"], err(v("estimator.r_CT_C_est"), v("dynamics.r_CT_C")),
                           [np.degrees(angle_between(a, b)) for a, b in zip(v("estimator.q_TC_est", 4),
                                                                            v("dynamics.q_TC", 4))],
                           r["estimator.est_valid"], err(v("estimator.omega_IT_T_est"), v("dynamics.omega_IT_T")),
                           err(v("estimator.v_TC_C_est"), v("dynamics.v_TC_C")),
                           [np.linalg.norm(x) for x in v("dynamics.v_TC_C")]])
    return log, classes.seen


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
