"""Closed loop with true states: station keeping, the time table, pointing, sliding.

The plant is the project's DynamicsBlock (``controller_plant.py``): two-body
orbits, rigid-body attitude, wheels and thrusters at the 0.1 s control step; the
truth wiring the systems use for design work (dynamics -> controller).
"""

import numpy as np
import pytest
from controller_plant import DynamicsPlant, run_loop

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.frames import angle_between
from rpo.blocks.scene.rig import R_LOS_C

DT = 0.1


def _angle_to_target(rec):
    """Boresight-to-target angle from the plant's truth (independent of the controller)."""
    u = rec["r_CT_C"] / np.linalg.norm(rec["r_CT_C"], axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(u @ R_LOS_C, -1, 1)))


@pytest.fixture(scope="module")
def full_run():
    """The default ~1000 s manoeuvre from a small initial error (0.4 m, 3 deg)."""
    plant = DynamicsPlant([0.3, 18.2, -0.2], q_CT0=[0.02, 0.01, 0.015, 1.0])
    rec = run_loop(ControllerBlock(), plant, 1000.0, DT)
    rec["err"] = np.linalg.norm(rec["r_TC_T"] - rec["r_req_T"], axis=1)
    return rec


def test_station_keeping_holds_within_5_cm(full_run):
    t, err = full_run["t"], full_run["err"]
    for a, b in ((100.0, 200.0), (950.0, 1000.0)):  # after the initial settling, and at the end
        assert err[(t >= a) & (t <= b)].max() <= 0.05


def test_time_table_followed_within_30_cm(full_run):
    t, err = full_run["t"], full_run["err"]
    transfers = ((t >= 200.0) & (t <= 500.0)) | ((t >= 700.0) & (t <= 900.0))
    assert err[transfers].max() <= 0.3
    # the chaser did move: it was at [0,18,10] at 700 s (paper Fig. 14 notes)
    i700 = int(round(700.0 / DT))
    np.testing.assert_allclose(full_run["r_TC_T"][i700], [0, 18, 10], atol=0.05)


def test_line_of_sight_within_1_degree(full_run):
    t = full_run["t"]
    theta = _angle_to_target(full_run)
    # the controller's eq. 15 equals the geometric angle
    np.testing.assert_allclose(np.degrees(full_run["theta_LOS"]), theta, atol=1e-5)  # arccos near 0: ~1e-6 deg round-off
    steady = ((t >= 100) & (t <= 200)) | ((t >= 550) & (t <= 700)) | (t >= 950)
    assert theta[steady].max() <= 1.0
    assert theta[t >= 100].max() <= 1.0  # also during the transfers with the LOS-rate reference
    assert theta[0] > 1.5  # it started off-target (1.8 deg)


def test_roll_about_los_converges(full_run):
    t = full_run["t"]
    # at [0,18,0] pointing and zero roll means {C} aligned with {T}
    i = int(round(180.0 / DT))
    assert np.degrees(angle_between(full_run["q_TC"][i], [0, 0, 0, 1.0])) < 0.5
    # at [0,18,10] the chaser is tilted about X_C only (no roll about the LOS axis Y_C)
    i = int(round(690.0 / DT))
    q = full_run["q_TC"][i]
    assert abs(q[1]) < 1e-3 and np.degrees(2 * np.arcsin(abs(q[0]))) == pytest.approx(29.05, abs=0.5)
    assert np.all(t >= 0)


def test_force_and_torque_within_actuator_limits(full_run):
    assert np.abs(full_run["F_C"]).max() <= 0.05 + 1e-12
    assert np.abs(full_run["T_C"]).max() <= 5e-3 + 1e-12
    assert all(np.all(np.isfinite(full_run[k])) for k in ("F_C", "T_C", "S_p", "S_a"))


def test_paper_law_lags_during_transfers():
    """Eq. 9 without the guidance velocity: the lag is v_req / k_p (metres), as designed."""
    plant = DynamicsPlant([0.0, 18.0, 0.0])
    ctrl = ControllerBlock({"pos_law": 0, "wp_n": 2, "wp_t": [0, 300] + [400 + i for i in range(6)]})
    rec = run_loop(ctrl, plant, 150.0, DT)
    lag = np.abs(rec["r_TC_T"][-1, 2] - rec["r_req_T"][-1, 2])
    v_req = rec["v_req_T"][-1, 2]
    assert lag == pytest.approx(v_req / 0.05, rel=0.1)  # S_p = 0 <=> v = -k_p r_e


def test_sliding_condition_outside_boundary_layer():
    """|S| decreases (S.dS/dt < 0) while outside the boundary layer, then stays near it."""
    plant = DynamicsPlant([3.0, 22.0, -2.0], q_CT0=[0.05, 0.03, 0.1, 1.0], omega_IC_C0=[0.2, -0.15, 0.25])
    ctrl = ControllerBlock()
    rec = run_loop(ctrl, plant, 150.0, DT)
    for S, eps in ((rec["S_p"], ctrl.params["eps_p"]), (rec["S_a"], ctrl.params["eps_a"])):
        nS = np.linalg.norm(S, axis=1)
        assert nS[0] > 2 * eps  # it did start outside
        first_in = int(np.argmax(nS < eps))
        assert first_in > 0
        V = 0.5 * nS[: first_in + 1] ** 2
        assert np.all(np.diff(V) < 0)  # Lyapunov V = |S|^2/2 decreasing at every sample
        assert nS[first_in:].max() < eps  # once inside it stays inside (no chattering out)


def test_estimate_outage_coasts_and_recovers():
    """est_valid false for 20 s, then NaN estimates for 5 s: coast, no NaN, re-converge."""
    def corrupt(t, u):
        if 50.0 <= t < 70.0:
            u = dict(u, est_valid=False)
        elif 70.0 <= t < 75.0:
            u = dict(u, r_CT_C=np.full(3, np.nan), q_TC=np.full(4, np.nan))
        return u

    plant = DynamicsPlant([0.0, 18.0, 0.0])
    rec = run_loop(ControllerBlock(), plant, 200.0, DT, corrupt=corrupt)
    t = rec["t"]
    out = (t >= 50.0) & (t < 75.0)
    assert rec["safe_mode"][out].all() and not rec["safe_mode"][t >= 75.1].any()
    assert np.all(rec["F_C"][out] == 0.0)
    for k in ("F_C", "T_C", "S_p", "S_a", "r_e_C", "theta_LOS"):
        assert np.all(np.isfinite(rec[k]))
    err = np.linalg.norm(rec["r_TC_T"] - rec["r_req_T"], axis=1)
    assert err[out].max() < 0.1       # a 25 s coast at 18 m along-track drifts centimetres
    assert err[t >= 190].max() < 0.05
