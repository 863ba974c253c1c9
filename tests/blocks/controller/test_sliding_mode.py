"""Eqs. 6-16 on hand-computed cases (signs, frames, saturation)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.controller import sliding_mode as sm
from rpo.blocks.frames import dcm
from rpo.blocks.scene.rig import R_LOS_C


def test_reaching_law_linear_and_saturated():
    S = np.array([3.0, 4.0, 0.0])  # |S| = 5
    F = sm.reaching_law(S, alpha=2.0, scale=1.5, eps=5.0)
    np.testing.assert_allclose(F, [-0.9, -1.2, 0.0])  # -2*1.5*S/(5+5)
    # far outside the boundary layer the magnitude tends to alpha*scale (eq. 6's bound)
    F_big = sm.reaching_law(1e6 * S, alpha=2.0, scale=1.5, eps=5.0)
    assert np.linalg.norm(F_big) == pytest.approx(3.0, rel=1e-5)
    assert np.linalg.norm(F_big) < 3.0
    # per-axis inertia scales each axis (eq. 10)
    T = sm.reaching_law(np.array([1.0, 1.0, 0.0]), 0.5, np.array([2.0, 4.0, 8.0]), 0.0)
    np.testing.assert_allclose(T, -0.5 * np.array([2.0, 4.0, 0.0]) / math.sqrt(2.0))


def test_cross_matches_numpy():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(2, 3))
    np.testing.assert_allclose(sm.cross(a, b), np.cross(a, b))


def test_position_errors_eq8_eq9_hand_case():
    # {C} turned +90 deg about Z relative to {T}: D_TC = Rz(90), D_CT = Rz(-90)
    D_CT = dcm(Rotation.from_euler("z", 90, degrees=True).as_quat()).T
    r_req_T = np.array([0.0, 18.0, 0.0])
    # D_CT r_req_T = Rz(-90) [0,18,0] = [18, 0, 0]
    r_CT_C = np.array([-18.5, 0.0, 0.2])  # chaser at r_C = [18.5, 0, -0.2]
    w_T = np.array([0.0, 0.0, 0.1])  # w x r_req = [-1.8, 0, 0] in {T} -> [0, 1.8, 0] in {C}
    v_TC_C = np.array([0.01, 1.8, 0.0])
    r_e, v_e = sm.position_errors(r_CT_C, v_TC_C, D_CT, w_T, r_req_T)
    np.testing.assert_allclose(r_e, [0.5, 0.0, -0.2], atol=1e-12)
    np.testing.assert_allclose(v_e, [0.01, 0.0, 0.0], atol=1e-12)
    # with the guidance velocity (variant 1): v_req_T = [0, 0, 0.05] -> [0, 0, 0.05] in {C}
    _, v_e1 = sm.position_errors(r_CT_C, v_TC_C, D_CT, w_T, r_req_T, np.array([0.0, 0.0, 0.05]))
    np.testing.assert_allclose(v_e1, [0.01, 0.0, -0.05], atol=1e-12)


def test_reference_acceleration_centripetal():
    # target spinning at w about Z, reference fixed in {T} at 18 m on Y: a = -w^2 r (towards the target)
    w = 0.0174533
    a = sm.reference_acceleration(np.eye(3), np.array([0, 0, w]), np.array([0, 18.0, 0]), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(a, [0.0, -w * w * 18.0, 0.0], atol=1e-15)
    # Coriolis: v_req along X in {T}, w about Z: 2 w x v = [0, 2 w v, 0]
    a = sm.reference_acceleration(np.eye(3), np.array([0, 0, w]), np.zeros(3), np.array([0.1, 0, 0]), np.zeros(3))
    np.testing.assert_allclose(a, [0.0, 2 * w * 0.1, 0.0], atol=1e-15)


def test_los_error_on_boresight_is_identity():
    theta, q_e = sm.los_error(np.array([0.0, -18.0, 0.0]), R_LOS_C)
    assert theta == 0.0
    np.testing.assert_allclose(q_e, [0, 0, 0, 1], atol=1e-15)


def test_los_error_eq12_15_hand_case():
    ang = math.radians(10.0)
    r_CT_C = 18.0 * np.array([math.sin(ang), -math.cos(ang), 0.0])  # target 10 deg towards +X
    theta, q_e = sm.los_error(r_CT_C, R_LOS_C)
    assert theta == pytest.approx(ang, abs=1e-12)
    # lambda = (r_CT x r_LOS)/|..| = [0, 0, -1] (by hand: z = sin*(-1) - (-cos)*0 < 0)
    np.testing.assert_allclose(q_e, [0.0, 0.0, -math.sin(ang / 2), math.cos(ang / 2)], atol=1e-12)
    # independent meaning: rotating the target direction by q_e's rotation puts it on the boresight
    moved = Rotation.from_quat(q_e).apply(r_CT_C / 18.0)
    np.testing.assert_allclose(moved, R_LOS_C, atol=1e-12)


def test_los_error_random_directions_rotate_onto_boresight():
    rng = np.random.default_rng(7)
    for r in rng.normal(size=(20, 3)) * 10.0:
        theta, q_e = sm.los_error(r, R_LOS_C)
        expected = math.acos(np.clip(r @ R_LOS_C / np.linalg.norm(r), -1, 1))
        assert theta == pytest.approx(expected, abs=1e-9)
        np.testing.assert_allclose(Rotation.from_quat(q_e).apply(r / np.linalg.norm(r)), R_LOS_C, atol=1e-9)
        assert abs(q_e[:3] @ R_LOS_C) < 1e-12  # lambda normal to the boresight: no roll from eq. 12


def test_los_error_target_behind_is_finite():
    theta, q_e = sm.los_error(np.array([0.0, 18.0, 0.0]), R_LOS_C)
    assert theta == pytest.approx(math.pi)
    assert np.all(np.isfinite(q_e)) and np.linalg.norm(q_e) == pytest.approx(1.0)
    np.testing.assert_allclose(Rotation.from_quat(q_e).apply([0, 1.0, 0]), R_LOS_C, atol=1e-12)


def test_attitude_surface_eq11_hand_case():
    w_e = np.array([0.01, -0.02, 0.03])
    q_e = np.array([0.1, 0.0, -0.2, math.sqrt(1 - 0.05)])
    q_TC = np.array([0.05, 0.3, -0.1, math.sqrt(1 - 0.0025 - 0.09 - 0.01)])
    S = sm.attitude_surface(w_e, q_e, q_TC, k_a1=0.5, k_a2=2.0)
    # S = w_e + 0.5*[0.1,0,-0.2] + 2.0*0.3*[0,1,0]
    np.testing.assert_allclose(S, [0.06, 0.58, -0.07], atol=1e-15)
    # the sign factors: a negative scalar part flips the terms (same rotation, -q)
    S_neg = sm.attitude_surface(w_e, -q_e, -q_TC, k_a1=0.5, k_a2=2.0)
    np.testing.assert_allclose(S_neg, S, atol=1e-15)


def test_roll_term_sign_drives_roll_error_to_zero():
    # chaser turned +phi about Y_C (the LOS axis) away from {T}: D_TC = Ry(phi)
    phi = 0.2
    q_TC = Rotation.from_rotvec([0, phi, 0]).as_quat()
    S = sm.attitude_surface(np.zeros(3), np.array([0, 0, 0, 1.0]), q_TC, 0.3, 0.3)
    # S_y > 0 so T_y < 0: the torque turns the chaser back (-Y), reducing phi
    assert S[1] == pytest.approx(0.3 * math.sin(phi / 2))


def test_rate_reference_paper_and_los():
    D_CT = np.eye(3)
    w_T = np.array([0.001, 0.002, 0.003])
    r_CT_C = np.array([0.0, -18.0, 0.0])
    v_TC_C = np.array([0.0, 0.0, 0.18])  # chaser moves +Z_C: the target drifts to -Z_C
    w0 = sm.rate_reference(D_CT, w_T, r_CT_C, v_TC_C, R_LOS_C, los_rate=False)
    np.testing.assert_allclose(w0, w_T)  # eq. 16
    w1 = sm.rate_reference(D_CT, w_T, r_CT_C, v_TC_C, R_LOS_C, los_rate=True)
    # LOS rate r x dr/dt/|r|^2 = [0,-18,0] x [0,0,-0.18]/324 = [0.01,0,0]; roll (Y) from the target
    np.testing.assert_allclose(w1, [0.01, 0.002, 0.0], atol=1e-15)
