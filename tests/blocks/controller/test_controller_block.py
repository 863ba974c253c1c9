"""Controller block: parameter checks, eqs. 6-16 end to end, safe behaviour."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.controller import ControllerBlock
from rpo.blocks.errors import ParameterError, PortError

POINTING = {"r_CT_C": np.array([0.0, -18.0, 0.0]), "v_TC_C": np.zeros(3), "q_TC": np.array([0, 0, 0, 1.0]),
            "omega_IT_T": np.zeros(3), "est_valid": True, "omega_IC_C": np.zeros(3)}


def _finite(y):
    return all(np.all(np.isfinite(v)) for v in y.values() if not isinstance(v, (bool, str)))


@pytest.mark.parametrize("name", ["k_p", "alpha_p", "eps_p", "k_a1", "k_a2", "alpha_a", "eps_a", "m_C"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_nonpositive_gain_raises(name, value):
    with pytest.raises(ParameterError, match=name):
        ControllerBlock({name: value})


def test_all_problems_reported_together():
    with pytest.raises(ParameterError) as exc:
        ControllerBlock({"k_p": 0.0, "eps_a": -1.0, "I_C": [0.04, 0.0, 0.04], "wp_n": 9})
    msg = str(exc.value)
    for name in ("k_p", "eps_a", "I_C", "wp_n"):
        assert name in msg


def test_bad_waypoint_table_raises():
    with pytest.raises(ParameterError, match="wp_t"):
        ControllerBlock({"wp_n": 3, "wp_t": [0, 50, 40, 0, 0, 0, 0, 0]})


def test_hand_case_eq6_to_eq16():
    ctrl = ControllerBlock()
    # chaser 1 m above its reference [0,18,0] (r_C = [0,18,1]), {C} = {T}, at rest
    u = dict(POINTING, r_CT_C=np.array([0.0, -18.0, -1.0]))
    y = ctrl.initialize(0.0, u)
    np.testing.assert_allclose(y["r_e_C"], [0, 0, 1.0], atol=1e-12)
    np.testing.assert_allclose(y["S_p"], [0, 0, 0.05], atol=1e-12)       # k_p * r_e
    F_expected = -0.012 * 3.59 * 0.05 / (0.05 + 0.06)                       # eq. 6, along Z
    np.testing.assert_allclose(y["F_C"], [0, 0, F_expected], atol=1e-12)
    # LOS: target seen 1/18 rad towards -Z_C: theta = atan(1/18), lambda = unit(r_CT x r_LOS) = -X
    theta = math.atan2(1.0, 18.0)
    assert y["theta_LOS"] == pytest.approx(theta, abs=1e-12)
    S_a = 0.3 * math.sin(theta / 2) * np.array([-1.0, 0, 0])
    np.testing.assert_allclose(y["S_a"], S_a, atol=1e-12)
    T = -0.094 * np.array([0.040, 0.035, 0.045]) * S_a / (np.linalg.norm(S_a) + 0.1567)
    np.testing.assert_allclose(y["T_C"], T, atol=1e-15)
    # T_x > 0 turns the boresight -Y_C towards -Z_C: where the target is
    assert Rotation.from_rotvec([0.1, 0, 0]).apply([0, -1.0, 0])[2] < 0


def test_saturation_bounds_force_and_torque():
    ctrl = ControllerBlock()
    u = dict(POINTING, r_CT_C=np.array([300.0, -18.0, 500.0]), omega_IC_C=np.array([2.0, -3.0, 1.0]))
    y = ctrl.initialize(0.0, u)
    assert np.linalg.norm(y["F_C"]) <= 0.012 * 3.59 + 1e-12          # |F| < alpha_p m (eq. 6)
    assert np.linalg.norm(y["F_C"]) > 0.99 * 0.012 * 3.59
    assert np.all(np.abs(y["T_C"]) <= 0.094 * np.array([0.040, 0.035, 0.045]) + 1e-15)
    # a small thruster clips the force per axis
    y = ControllerBlock({"thr_F_max": 0.01}).initialize(0.0, u)
    assert np.abs(y["F_C"]).max() == pytest.approx(0.01)
    y = ControllerBlock({"T_max": [1e-4] * 3}).initialize(0.0, u)
    assert np.abs(y["T_C"]).max() == pytest.approx(1e-4)


def test_law_variants_and_guidance_feedforward():
    # on the transfer at t=350 s, exactly at the reference with the reference's velocity
    probe = ControllerBlock()
    ref = probe.table.reference(350.0)
    u = dict(POINTING, r_CT_C=-ref[0], v_TC_C=ref[1].copy())
    out = {law: ControllerBlock({"pos_law": law}).step(349.9, 0.1, u) for law in (0, 1, 2)}
    np.testing.assert_allclose(out[1]["S_p"], 0.0, atol=1e-15)            # v_e includes v_req
    np.testing.assert_allclose(out[2]["F_C"], 3.59 * ref[2], atol=1e-15)  # pure m * a_req
    np.testing.assert_allclose(out[0]["S_p"], ref[1], atol=1e-15)         # paper: v_e = v_C
    np.testing.assert_allclose(out[1]["r_req_T"], ref[0])
    np.testing.assert_allclose(out[1]["v_req_T"], ref[1])


@pytest.mark.parametrize("bad", [
    {"est_valid": False},
    {"r_CT_C": np.array([np.nan, -18.0, 0.0])},
    {"v_TC_C": np.array([0.0, np.inf, 0.0])},
    {"q_TC": np.array([np.nan] * 4)},
    {"q_TC": np.zeros(4)},
    {"omega_IT_T": np.array([0.0, 0.0, np.nan])},
])
def test_invalid_estimate_coasts_and_damps_rate(bad):
    ctrl = ControllerBlock()
    good = ctrl.initialize(0.0, dict(POINTING, r_CT_C=np.array([0.5, -18.0, 0.2])))
    u = dict(POINTING, **bad, omega_IC_C=np.array([0.01, 0.0, -0.02]))
    y = ctrl.step(0.0, 0.1, u)
    assert y["safe_mode"] is True and _finite(y)
    np.testing.assert_array_equal(y["F_C"], 0.0)                       # coast
    assert y["T_C"][0] < 0 and y["T_C"][2] > 0                          # opposes the gyro rate
    np.testing.assert_allclose(y["S_p"], good["S_p"])                   # diagnostics held
    assert y["theta_LOS"] == good["theta_LOS"]
    back = ctrl.step(0.1, 0.1, POINTING)                                # recovers at once
    assert back["safe_mode"] is False and _finite(back)


def test_nan_gyro_gives_zero_torque_but_position_control():
    ctrl = ControllerBlock()
    u = dict(POINTING, r_CT_C=np.array([0.0, -18.0, -1.0]), omega_IC_C=np.array([np.nan, 0.0, 0.0]))
    y = ctrl.initialize(0.0, u)
    assert y["safe_mode"] is True and _finite(y)
    np.testing.assert_array_equal(y["T_C"], 0.0)
    assert y["F_C"][2] < 0


def test_wrong_size_is_a_wiring_error():
    with pytest.raises(PortError, match="r_CT_C"):
        ControllerBlock().initialize(0.0, dict(POINTING, r_CT_C=np.zeros(2)))


def test_step_uses_guidance_at_end_of_step():
    ctrl = ControllerBlock()
    y = ctrl.step(399.9, 0.1, POINTING)
    np.testing.assert_allclose(y["r_req_T"], ctrl.table.reference(400.0)[0])


def test_docs_variable_table_is_current():
    from pathlib import Path

    from rpo.blocks.controller import SPEC

    text = (Path(__file__).resolve().parents[3] / "docs" / "blocks" / "controller.md").read_text()
    table = text.split("<!-- table:begin -->\n")[1].split("<!-- table:end -->")[0].strip()
    assert table == SPEC.markdown_table(), "docs/blocks/controller.md table is stale"
