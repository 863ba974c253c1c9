"""Attitude motion, wheels and thrusters against conservation laws and closed forms."""

import math

import numpy as np
import pytest

from rpo.blocks import frames
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.dynamics.attitude import euler_rates, inertia_problems

I_ASYM = np.array([[1300.0, 40.0, -25.0], [40.0, 1700.0, 60.0], [-25.0, 60.0, 2000.0]])


def _run(params, t_end, dt=0.1, u=None):
    b = DynamicsBlock(params)
    outs = [b.initialize(0.0, u or {})]
    for k in range(int(round(t_end / dt))):
        outs.append(b.step(k * dt, dt, u or {}))
    return b, outs


def test_torque_free_tumbling_conserves_momentum_and_energy():
    w0 = np.array([0.05, 0.1, -0.08])  # ~8 deg/s, near the intermediate axis: a real tumble
    _, outs = _run({"I_T": I_ASYM.reshape(-1), "omega_IT_T0": w0, "q_TH0": [0.1, -0.3, 0.2, 0.9]}, 1200.0)
    H_I, E = [], []
    for o in outs[::50]:
        w = o["omega_IT_T"]
        H_I.append(frames.dcm(o["q_TI"]).T @ (I_ASYM @ w))
        E.append(0.5 * w @ I_ASYM @ w)
    H_I, E = np.array(H_I), np.array(E)
    assert np.ptp(np.array([o["omega_IT_T"] for o in outs]), axis=0).min() > 0.01  # it does tumble
    # RK4 at omega*h ~ 0.014: local error ~(omega h)^5 / 120 ~ 5e-12 per step over 12000 steps,
    # mostly cancelling; measured |dH|/|H| = 4e-11, dE/E = 4e-13. Bounds leave ~25x.
    np.testing.assert_allclose(H_I, np.broadcast_to(H_I[0], H_I.shape), rtol=0, atol=1e-9 * np.linalg.norm(H_I[0]))
    np.testing.assert_allclose(E, E[0], rtol=1e-11)


def test_axisymmetric_body_precesses_at_the_analytic_rate():
    """I1 = I2: w3 constant, dw1/dt = -lambda w2, dw2/dt = lambda w1, lambda = (I3 - I1)/I1 w3."""
    I1, I3 = 1500.0, 2100.0
    w0 = np.array([0.03, 0.0, 0.09])
    t_end = 600.0
    _, outs = _run({"I_T": [I1, 0, 0, 0, I1, 0, 0, 0, I3], "omega_IT_T0": w0}, t_end)
    lam = (I3 - I1) / I1 * w0[2]
    ts = np.arange(len(outs)) * 0.1
    ref = np.stack([w0[0] * np.cos(lam * ts), w0[0] * np.sin(lam * ts), np.full_like(ts, w0[2])], axis=1)
    np.testing.assert_allclose([o["omega_IT_T"] for o in outs], ref, atol=1e-12)


def test_euler_rates_of_a_body_at_rest_are_inverse_inertia_times_torque():
    I = tuple(I_ASYM.reshape(-1))
    I_inv = tuple(np.linalg.inv(I_ASYM).reshape(-1))
    T = np.array([0.3, -0.2, 0.5])
    np.testing.assert_allclose(euler_rates((0.0, 0.0, 0.0), I, I_inv, tuple(T), (1.0, 2.0, 3.0)),
                               np.linalg.solve(I_ASYM, T), rtol=1e-14)
    # gyroscopic term with wheel momentum: w x (I w + h)
    w, h = np.array([0.01, -0.02, 0.03]), np.array([0.1, 0.0, -0.2])
    np.testing.assert_allclose(euler_rates(tuple(w), I, I_inv, (0.0, 0.0, 0.0), tuple(h)),
                               np.linalg.solve(I_ASYM, -np.cross(w, I_ASYM @ w + h)), rtol=1e-13)


@pytest.mark.parametrize("bad, word", [
    (np.diag([1.0, -2.0, 3.0]), "positive definite"),
    (np.array([[1.0, 0.5, 0], [0.0, 1, 0], [0, 0, 1]]), "symmetric"),
    (np.diag([1.0, 1.0, 3.0]), "triangle"),
])
def test_inertia_problems_name_the_parameter(bad, word):
    (msg,) = inertia_problems("I_C", bad.reshape(-1))
    assert "I_C" in msg and word in msg


# --- wheels ----------------------------------------------------------------------
I_C = np.array([[0.040, 0.002, 0.0], [0.002, 0.035, -0.001], [0.0, -0.001, 0.045]])


def test_constant_torque_spins_the_chaser_up_and_the_wheels_down():
    """From rest, total momentum I w + h stays 0 (internal torque), so w = I^-1 T t exactly
    and h = -T t, until the first wheel reaches its momentum limit."""
    T = np.array([1e-3, -2e-3, 1.5e-3])
    params = {"I_C": I_C.reshape(-1), "wheel_torque_max": [5e-3] * 3, "wheel_h_max": [0.03] * 3}
    _, outs = _run(params, 10.0, u={"T_C": T})
    t = 10.0
    np.testing.assert_allclose(outs[-1]["omega_IC_C"], np.linalg.solve(I_C, T) * t, rtol=1e-12)
    np.testing.assert_allclose(outs[-1]["h_wheels_C"], -T * t, rtol=1e-12)
    np.testing.assert_allclose(outs[-1]["T_applied_C"], T, rtol=1e-12)


def test_wheel_momentum_limit_stops_the_torque():
    T = np.array([2e-3, -1e-3, 0.0])
    h_max = 0.01  # reached by axis 1 at 5 s, axis 2 at 10 s
    _, outs = _run({"I_C": I_C.reshape(-1), "wheel_h_max": [h_max] * 3}, 20.0, u={"T_C": T})
    h = np.array([o["h_wheels_C"] for o in outs])
    ts = np.arange(len(outs)) * 0.1
    expected = np.stack([-np.minimum(T[0] * ts, h_max), np.minimum(-T[1] * ts, h_max), 0 * ts], axis=1)
    np.testing.assert_allclose(h, expected, atol=1e-15)
    np.testing.assert_allclose(outs[-1]["T_applied_C"], 0.0, atol=1e-15)
    # I w + h = 0 throughout (no external torque): the body stops accelerating too
    for o in outs[::20]:
        np.testing.assert_allclose(I_C @ o["omega_IC_C"] + o["h_wheels_C"], 0.0, atol=1e-15)
    np.testing.assert_allclose(outs[-1]["omega_IC_C"], np.linalg.solve(I_C, [h_max, -h_max, 0.0]), rtol=1e-12)


def test_wheel_torque_limit_saturates():
    T_max = 2e-3
    _, outs = _run({"I_C": I_C.reshape(-1), "wheel_torque_max": [T_max] * 3}, 1.0,
                   u={"T_C": [0.05, -0.05, 1e-3]})
    np.testing.assert_allclose(outs[-1]["T_applied_C"], [T_max, -T_max, 1e-3], rtol=1e-14)
    np.testing.assert_allclose(outs[-1]["h_wheels_C"], [-T_max, T_max, -1e-3], rtol=1e-12)


# --- thrusters ---------------------------------------------------------------------
def _thrust_run(F, params=None, t_end=10.0):
    """Same start with and without thrust: the difference removes the common gravity."""
    p = {"r_TC_H0": [0.0, 18.0, 0.0], **(params or {})}
    b1, o1 = _run(p, t_end, u={"F_C": F})
    b0, o0 = _run(p, t_end)
    return b1, o1, b0, o0


def test_constant_force_gives_the_expected_delta_v():
    F = np.array([0.02, -0.01, 0.03])
    m = 3.59
    t = 10.0
    q_CT0 = frames.quat(np.array([[0, 1.0, 0], [-1.0, 0, 0], [0, 0, 1.0]]))  # chaser turned 90 deg about Z
    b1, o1, b0, o0 = _thrust_run(F, {"q_CT0": q_CT0})
    dv_I = b1.v_C_I - b0.v_C_I
    D_IC = frames.dcm(o1[0]["q_CI"]).T
    # the chaser does not rotate; gravity-gradient on the displacement 1/2 a t^2 ~ 0.2 m adds
    # ~3 n^2 * 0.2 m * t ~ 7e-6 m/s
    np.testing.assert_allclose(dv_I, D_IC @ F / m * t, atol=1e-5)
    np.testing.assert_allclose(o1[-1]["v_TC_C"] - o0[-1]["v_TC_C"], F / m * t, atol=1e-5)
    np.testing.assert_allclose(o1[-1]["F_applied_C"], F, rtol=1e-15)
    # and the position follows 1/2 F/m t^2
    np.testing.assert_allclose(b1.r_C_I - b0.r_C_I, 0.5 * D_IC @ F / m * t**2, atol=3e-5)


def test_force_limit_saturates():
    F_max = np.array([0.01, 0.02, 0.03])
    b1, o1, b0, _ = _thrust_run(np.array([1.0, -1.0, 0.01]), {"thrust_max": F_max}, t_end=1.0)
    applied = np.array([0.01, -0.02, 0.01])
    np.testing.assert_allclose(o1[-1]["F_applied_C"], applied, rtol=1e-15)
    D_IC = frames.dcm(o1[0]["q_CI"]).T
    np.testing.assert_allclose(b1.v_C_I - b0.v_C_I, D_IC @ applied / 3.59 * 1.0, atol=1e-8)


def test_thrust_follows_the_rotating_chaser():
    """Spinning at w about Z_C, a constant F along X_C gives the rotated-impulse integral."""
    w, F, m, t = 0.2, 0.03, 3.59, 5.0
    b1, o1, b0, _ = _thrust_run(np.array([F, 0.0, 0.0]), {"omega_IC_C0": [0.0, 0.0, w]}, t_end=t)
    D_IC0 = frames.dcm(o1[0]["q_CI"]).T
    # x_C(t) = D_IC0 [cos wt, sin wt, 0] -> integral F/m over [0, t]
    dv_C0 = F / m * np.array([math.sin(w * t) / w, (1 - math.cos(w * t)) / w, 0.0])
    np.testing.assert_allclose(b1.v_C_I - b0.v_C_I, D_IC0 @ dv_C0, atol=1e-6)
