"""Scenario A variants in plain Python for the acquisition, range and track tests.

Dynamics + camera + estimator through the master's in-process adapter (as
``test_scenario_a_plain.py``): the chaser holds station ``range_m`` along-track
turning with {H}, the target tumbles at ``omega_IT_T0``; images every 5 s,
the estimator steps at 0.5 s, ``end-of-step`` publication.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.frames import angle_between, inverse
from rpo.renderer.block import CameraBlock
from rpo.systems.master.inprocess import BlockSystem, simulate_blocks
from rpo.systems.master.options import RunOptions
from rpo.systems.wiring import connect_vision

ALT = 500e3
I_T = [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0]
STEP, IMAGE = 0.5, 5.0


def run_scenario(omega_IT_T0: Any, range_m: float = 18.7, stop: float = 60.0, est: dict | None = None,
                 manipulators: tuple = (), q_TH0: Any = (0.0, 0.0, 0.0, 1.0)) -> dict[str, np.ndarray]:
    """Run the loop; per recorded step end: time, errors [m, deg], est_valid, track_state, rate error [deg/s].

    ``q_TH0`` is the target's attitude in {H} at t0; the chaser starts aligned
    with {H} (``q_CT0`` its inverse), so it is also the true ``q_TC`` at t0.
    """
    n = mean_motion(R_E + ALT)
    dyn = DynamicsBlock({"altitude_m": ALT, "r_TC_H0": [0.0, range_m, 0.0], "omega_IT_T0": list(omega_IT_T0),
                         "I_T": I_T, "omega_IC_C0": [0.0, 0.0, n], "sun_H0": [0.3, 1.0, 0.4],
                         "q_TH0": list(q_TH0), "q_CT0": list(inverse(np.asarray(q_TH0, float)))})
    params = {"altitude_m": ALT, "I_T": I_T, "r_CT_C0": [0.0, -range_m, 0.0], "q_TC0": [0.0, 0.0, 0.0, 1.0]}
    params.update(est or {})
    s = BlockSystem("scenario_a_variant", base_step=STEP)
    s.add("dynamics", dyn, STEP)
    s.add("camera", CameraBlock(), IMAGE)
    s.add("estimator", VisionEstimatorBlock(params), STEP)
    connect_vision(s, applied_thrust=False)  # F_C unconnected: no thrust
    record = ["estimator.r_CT_C_est", "estimator.q_TC_est", "estimator.est_valid", "estimator.track_state",
              "estimator.omega_IT_T_est", "estimator.meas_reliable", "dynamics.r_CT_C", "dynamics.q_TC",
              "dynamics.omega_IT_T"]
    r = simulate_blocks(s, RunOptions(stop_time=stop, algorithm="end-of-step", record=record,
                                      manipulators=manipulators)).samples[1:]

    def v(name, size=3):
        return np.column_stack([r[f"{name}[{i}]"] for i in range(1, size + 1)])

    return {
        "t": np.asarray(r["time"], float),
        "pos_m": np.linalg.norm(v("estimator.r_CT_C_est") - v("dynamics.r_CT_C"), axis=1),
        "att_deg": np.array([np.degrees(angle_between(a, b)) for a, b in zip(v("estimator.q_TC_est", 4),
                                                                            v("dynamics.q_TC", 4))]),
        "rate_deg_s": np.degrees(np.linalg.norm(v("estimator.omega_IT_T_est") - v("dynamics.omega_IT_T"), axis=1)),
        "valid": np.asarray(r["estimator.est_valid"], float) > 0.5,
        "state": np.asarray(r["estimator.track_state"], int),
        "reliable": np.asarray(r["estimator.meas_reliable"], float) > 0.5,
    }
