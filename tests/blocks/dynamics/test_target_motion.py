"""Target motion from physical parameters against the analytic torque-free solution."""

import math

import numpy as np
import pytest

from rpo.blocks import frames
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.dynamics.attitude import euler_rates, inertia_tuples
from rpo.blocks.dynamics.target_motion import Nutation, tumble
from rpo.blocks.errors import ParameterError

DEG = math.pi / 180.0
# scenario C's body: 1 deg/s spin, 15 deg nutation, oblate I_a/I_t = 1.2, symmetry axis Y_T
NUT = Nutation(spin_rate=1.0 * DEG, nutation_angle=15.0 * DEG, I_t=1500.0, inertia_ratio=1.2, axis=1)
H_H, U_H = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])


def _fly(nut, t_end, dt=0.5):
    q_TH0, w0 = nut.initial_state(H_H, U_H)
    b = DynamicsBlock({"q_TH0": q_TH0, "omega_IT_T0": w0, "I_T": nut.inertia(), "max_step_s": dt})
    outs = [b.initialize(0.0, {})]
    for k in range(int(round(t_end / dt))):
        outs.append(b.step(k * dt, dt, {}))
    t = dt * np.arange(len(outs))
    return t, np.array([o["q_TI"] for o in outs]), np.array([o["omega_IT_T"] for o in outs])


def test_initial_state_has_the_requested_momentum_direction_and_angle():
    q_TH0, w0 = NUT.initial_state(H_H, U_H)
    I = np.array(NUT.inertia()).reshape(3, 3)
    H_H_dir = frames.dcm(q_TH0).T @ (I @ w0)
    np.testing.assert_allclose(H_H_dir / np.linalg.norm(H_H_dir), H_H, atol=1e-12)
    e_a_H = frames.dcm(q_TH0).T @ np.eye(3)[1]
    assert math.degrees(math.acos(e_a_H @ H_H)) == pytest.approx(15.0, abs=1e-9)
    assert w0[1] == pytest.approx(1.0 * DEG)


def test_integrated_nutation_matches_body_cone_space_cone_and_constant_angle():
    t, q_TI, w_T = _fly(NUT, 720.0)
    # body cone: omega in {T} against the closed form (lambda = 0.2 deg/s)
    w_ref = np.array([NUT.omega_T(tk) for tk in t])
    # RK4 at |omega| h = 1e-4 rad: truncation ~1e-18 per step; 1e-12 rad/s is round-off headroom
    np.testing.assert_allclose(w_T, w_ref, rtol=0, atol=1e-12)
    I = np.array(NUT.inertia()).reshape(3, 3)
    h_I = frames.dcm(q_TI[0]).T @ (I @ w_T[0])
    h_I /= np.linalg.norm(h_I)
    e_a_I = np.array([frames.dcm(q).T @ np.eye(3)[1] for q in q_TI])
    theta = np.degrees(np.arccos(np.clip(e_a_I @ h_I, -1, 1)))
    np.testing.assert_allclose(theta, 15.0, atol=1e-8)  # nutation angle constant
    # space cone: the azimuth of e_a about h advances at phi_dot = I_a w3 / (I_t cos theta)
    x = e_a_I[0] - (e_a_I[0] @ h_I) * h_I
    x /= np.linalg.norm(x)
    y = np.cross(h_I, x)
    phi = np.unwrap(np.arctan2(e_a_I @ y, e_a_I @ x))
    np.testing.assert_allclose(phi, NUT.space_cone_rate * t, rtol=0, atol=1e-9)
    assert NUT.space_cone_rate == pytest.approx(1.2 * DEG / math.cos(15 * DEG))
    assert NUT.body_cone_rate == pytest.approx(0.2 * DEG)


def test_prolate_body_cones_the_other_way():
    prolate = Nutation(1.0 * DEG, 10.0 * DEG, 1500.0, 0.6, axis=2)
    t, _, w_T = _fly(prolate, 300.0)
    assert prolate.body_cone_rate < 0.0
    np.testing.assert_allclose(w_T, [prolate.omega_T(tk) for tk in t], rtol=0, atol=1e-12)


def test_closed_form_body_cone_solves_eulers_equations():
    I, I_inv = inertia_tuples(NUT.inertia())
    w = NUT.omega_T(37.0)
    h = 1e-3  # central difference of the closed form: error ~ lambda^3 h^2 |w_t|
    fd = (NUT.omega_T(37.0 + h) - NUT.omega_T(37.0 - h)) / (2 * h)
    np.testing.assert_allclose(euler_rates(tuple(w), I, I_inv, (0.0,) * 3, (0.0,) * 3), fd, rtol=0, atol=1e-15)
    assert np.linalg.norm(fd) > 1e-6


def test_tumble_builds_rate_and_inertia():
    w, I = tumble(1.0 * DEG, [1.0, -1.0, 1.0], [1300.0, 1700.0, 2000.0])
    assert np.linalg.norm(w) == pytest.approx(1.0 * DEG)
    assert np.allclose(np.array(w) / np.linalg.norm(w), np.array([1, -1, 1]) / math.sqrt(3))
    assert I[4] == 1700.0


@pytest.mark.parametrize("kwargs, word", [
    ({"nutation_angle": 1.6}, "nutation_angle"), ({"I_t": 0.0}, "I_t"),
    ({"inertia_ratio": -1.0}, "inertia_ratio"), ({"axis": 3}, "axis")])
def test_bad_nutation_parameters_are_named(kwargs, word):
    args = {"spin_rate": 0.01, "nutation_angle": 0.2, "I_t": 1.0, "inertia_ratio": 1.2, **kwargs}
    with pytest.raises(ParameterError, match=word):
        Nutation(**args)


def test_impossible_tumble_inertia_is_refused():
    with pytest.raises(ParameterError, match="triangle"):
        tumble(0.01, [1, 0, 0], [1.0, 1.0, 5.0])
