"""DynamicsBlock: frames of the outputs, velocities, gyro, bad input, sub-steps, integrator."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from rpo.blocks import frames
from rpo.blocks.dynamics import SPEC, DynamicsBlock
from rpo.blocks.dynamics.propagator import derivative
from rpo.blocks.errors import ParameterError, PortError

TUMBLE = {"q_TH0": [0.2, -0.1, 0.4, 0.8], "omega_IT_T0": [0.02, -0.03, 0.01],
          "q_CT0": [-0.3, 0.1, 0.2, 0.9], "omega_IC_C0": [0.01, 0.02, -0.015],
          "r_TC_H0": [3.0, 18.0, -2.0], "v_TC_H0": [0.01, -0.02, 0.005], "j2_on": True,
          "raan_rad": 0.7, "arg_lat_rad": 2.1}


def _run(params, n, dt=0.1, u=None):
    b = DynamicsBlock(params)
    outs = [b.initialize(0.0, u or {})]
    for k in range(n):
        outs.append(b.step(k * dt, dt, u or {}))
    return b, outs


def test_outputs_declared_by_the_spec():
    _, outs = _run({}, 1)
    assert set(outs[-1]) == {p.name for p in SPEC.outputs}
    for p in SPEC.outputs:
        assert np.shape(outs[-1][p.name]) == (p.size,), p.name


def test_default_geometry_at_t0():
    """{T} aligned with {H}, {C} with {T}; the chaser at [0, 18, 0]: the boresight -Y_C sees the
    target, and the Sun is along +Y_T (light travelling along -Y_T)."""
    _, (y0,) = _run({}, 0)
    np.testing.assert_allclose(y0["r_TC_H"], [0, 18, 0], atol=1e-12)
    np.testing.assert_allclose(y0["r_CT_C"], [0, -18, 0], atol=1e-12)
    np.testing.assert_allclose(y0["v_TC_H"], 0.0, atol=1e-15)
    assert frames.angle_between(y0["q_TC"], frames.IDENTITY_Q) < 1e-12
    assert frames.angle_between(y0["q_TI"], y0["q_HI"]) < 1e-12
    np.testing.assert_allclose(y0["sun_T"], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(y0["sun_C"], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(y0["omega_IT_T"], 0.0)
    # v_TC_C: inertial derivative of r_C - r_T; a chaser fixed in {H} at 18 m along-track moves
    # at n x r relative to the inertially fixed {C}: n * 18 m along -X
    n = np.sqrt(3.986004418e14 / (6378137.0 + 500e3) ** 3)
    np.testing.assert_allclose(y0["v_TC_C"], [-n * 18, 0, 0], rtol=1e-12)


def test_outputs_are_consistent_frame_transforms():
    b, outs = _run(TUMBLE, 300)
    y = outs[-1]
    D_TI, D_CI, D_HI = frames.dcm(y["q_TI"]), frames.dcm(y["q_CI"]), frames.dcm(y["q_HI"])
    np.testing.assert_allclose(y["r_CT_C"], -D_CI @ D_HI.T @ y["r_TC_H"], atol=1e-12)
    assert frames.angle_between(y["q_TC"], frames.compose(y["q_TI"], frames.inverse(y["q_CI"]))) < 1e-12
    np.testing.assert_allclose(y["sun_T"], D_TI @ D_CI.T @ y["sun_C"], atol=1e-13)
    # Hill frame rebuilt with numpy cross products from the absolute target state
    r, v = b.r_T_I, b.v_T_I
    x, z = r / np.linalg.norm(r), np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    np.testing.assert_allclose(D_HI, np.array([x, np.cross(z, x), z]), atol=1e-13)
    np.testing.assert_allclose(y["r_TC_H"], D_HI @ (b.r_C_I - b.r_T_I), atol=1e-8)
    for name in ("q_TI", "q_CI", "q_TC", "q_HI"):
        assert y[name][3] >= 0.0 and abs(np.linalg.norm(y[name]) - 1.0) < 1e-14


def test_sun_is_fixed_in_inertial_space():
    _, outs = _run({**TUMBLE, "sun_H0": [0.3, 2.0, -0.5]}, 200, dt=0.5)
    sun_I = [frames.dcm(o["q_CI"]).T @ o["sun_C"] for o in outs]
    np.testing.assert_allclose(sun_I, np.broadcast_to(sun_I[0], (len(outs), 3)), atol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(sun_I[0]), 1.0, rtol=1e-15)


def test_velocities_are_the_derivatives_of_the_positions():
    """v_TC_H = d/dt r_TC_H (Hill frame) and D_IC v_TC_C = d/dt (D_IH r_TC_H), by central differences."""
    dt = 0.1
    _, outs = _run(TUMBLE, 20, dt=dt)
    for k in (5, 15):
        yp, ym, y = outs[k + 1], outs[k - 1], outs[k]
        # central difference error ~ r''' dt^2 / 6 ~ n^3 r dt^2 ~ 1e-10 m/s
        np.testing.assert_allclose((yp["r_TC_H"] - ym["r_TC_H"]) / (2 * dt), y["v_TC_H"], atol=1e-9)
        r_I = lambda o: frames.dcm(o["q_HI"]).T @ o["r_TC_H"]  # noqa: E731
        v_I = frames.dcm(y["q_CI"]).T @ y["v_TC_C"]
        np.testing.assert_allclose((r_I(yp) - r_I(ym)) / (2 * dt), v_I, atol=1e-9)


def test_gyro_noise_is_seeded_with_the_declared_statistics():
    bias, sigma = np.array([1e-4, -2e-4, 5e-5]), 3e-5
    p = {"gyro_bias_C": bias, "gyro_sigma": sigma, "gyro_seed": 42, "omega_IC_C0": [0.01, 0.0, 0.0]}
    _, o1 = _run(p, 2000)
    _, o2 = _run(p, 2000)
    _, o3 = _run({**p, "gyro_seed": 43}, 5)
    e = np.array([o["omega_gyro_C"] - o["omega_IC_C"] for o in o1])
    np.testing.assert_array_equal(e, [o["omega_gyro_C"] - o["omega_IC_C"] for o in o2])
    assert not np.allclose(o3[-1]["omega_gyro_C"], o1[5]["omega_gyro_C"])
    n = len(e)  # 2001 samples: mean within 4 sigma/sqrt(n), std within ~4 * 1/sqrt(2n)
    np.testing.assert_allclose(e.mean(axis=0), bias, atol=4 * sigma / np.sqrt(n))
    np.testing.assert_allclose(e.std(axis=0), sigma, rtol=4 / np.sqrt(2 * n))


@pytest.mark.parametrize("params, words", [
    ({"m_C": -1.0}, ["m_C", "-1.0"]),
    ({"m_C": 0.0}, ["m_C", "0.0"]),
    ({"I_T": [1.0, 0, 0, 0, -1.0, 0, 0, 0, 1.0]}, ["I_T", "positive definite", "-1.0"]),
    ({"I_C": [0.04, 0.1, 0, 0.1, 0.035, 0, 0, 0, 0.045]}, ["I_C", "positive definite"]),
    ({"I_C": [1.0, 0, 0]}, ["I_C", "expected 9"]),
    ({"ecc": 0.5}, ["perigee", "ecc=0.5"]),
    ({"sun_H0": [0, 0, 0]}, ["sun_H0"]),
    ({"h_wheels_C0": [0.1, 0, 0]}, ["h_wheels_C0"]),
    ({"wheel_h_maxx": 1.0}, ["wheel_h_maxx"]),
])
def test_bad_parameters_raise_naming_the_parameter_and_value(params, words):
    with pytest.raises(ParameterError) as exc:
        DynamicsBlock(params)
    for w in words:
        assert w in str(exc.value)


def test_all_parameter_problems_are_reported_together():
    with pytest.raises(ParameterError) as exc:
        DynamicsBlock({"I_T": np.diag([1.0, -2, 3]).reshape(-1), "I_C": np.diag([1.0, 1, 5]).reshape(-1)})
    assert "I_T" in str(exc.value) and "I_C" in str(exc.value)


@pytest.mark.parametrize("u, words", [
    ({"F_C": [np.nan, 0.0, 0.0]}, ["F_C", "not finite", "nan"]),
    ({"T_C": [0.0, np.inf, 0.0]}, ["T_C", "not finite"]),
    ({"F_C": [1.0, 2.0]}, ["F_C", "expected 3"]),
])
def test_bad_inputs_raise_port_error(u, words):
    b = DynamicsBlock()
    b.initialize(0.0, {})
    with pytest.raises(PortError) as exc:
        b.step(0.0, 0.1, u)
    for w in words:
        assert w in str(exc.value)
    with pytest.raises(PortError):
        b.step(0.0, -0.1, {})


def test_a_long_step_equals_the_same_number_of_short_steps():
    u = {"F_C": [0.01, 0.0, -0.02], "T_C": [1e-3, -1e-3, 2e-3]}
    p = {**TUMBLE, "wheel_h_max": [0.004] * 3}  # the limit is reached inside the long step
    b1, _ = _run(p, 50, dt=0.1, u=u)
    b2, _ = _run(p, 1, dt=5.0, u=u)
    np.testing.assert_array_equal(b1.x, b2.x)


def test_rk4_matches_dop853_over_1200s():
    """The 0.1 s RK4 against DOP853 (rtol 1e-12) on the same equations (bench reports one orbit)."""
    u = {"F_C": np.array([1e-3, -5e-4, 2e-4]), "T_C": np.array([1e-6, -1e-6, 5e-7])}
    b, _ = _run(TUMBLE, 12000, u=u)
    b0 = DynamicsBlock(TUMBLE)
    b0.initialize(0.0, u)
    F, tau = tuple(u["F_C"]), tuple(u["T_C"])
    f = lambda t, y: np.array(derivative(tuple(y.tolist()), b0.model, F, tau))  # noqa: E731
    ref = solve_ivp(f, (0.0, 1200.0), np.array(b0.x), method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    x = np.array(b.x)
    # measured (2 vCPU Xeon): 2.6e-10 m, 4.8e-13 m/s, 1.7e-12 rad, 3.5e-11 rad; bounds leave ~30x
    np.testing.assert_allclose(x[6:9], ref[6:9], atol=1e-8)  # relative position [m]
    np.testing.assert_allclose(x[9:12], ref[9:12], atol=1e-11)
    assert (Rotation.from_quat(x[12:16]).inv() * Rotation.from_quat(ref[12:16])).magnitude() < 1e-10
    assert (Rotation.from_quat(x[19:23]).inv() * Rotation.from_quat(ref[19:23])).magnitude() < 1e-9


def test_thrust_scale_scales_the_saturated_command():
    """thrust_scale multiplies the clipped command: the limit scales with the thruster."""
    u = {"F_C": [0.08, -0.02, 0.01]}  # x beyond thrust_max = 0.05 N, y and z within
    _, outs = _run({"thrust_scale": [1.1, 0.9, 1.0]}, 1, u=u)
    np.testing.assert_array_equal(outs[-1]["F_applied_C"], [0.05 * 1.1, -0.02 * 0.9, 0.01])
    _, nominal = _run({}, 1, u=u)
    np.testing.assert_array_equal(nominal[-1]["F_applied_C"], [0.05, -0.02, 0.01])


def test_thrust_scale_equals_a_scaled_command_within_the_limit():
    """A scale error on an unsaturated command moves the chaser as the scaled command does."""
    scale = [1.05, 0.95, 1.02]
    F = [0.01, -0.02, 0.015]
    _, scaled = _run({**TUMBLE, "thrust_scale": scale}, 20, u={"F_C": F})
    _, commanded = _run(TUMBLE, 20, u={"F_C": [f * s for f, s in zip(F, scale)]})
    for name in ("r_TC_H", "v_TC_H", "F_applied_C"):
        np.testing.assert_array_equal(scaled[-1][name], commanded[-1][name], err_msg=name)
    _, unscaled = _run(TUMBLE, 20, u={"F_C": F})
    assert not np.array_equal(scaled[-1]["v_TC_H"], unscaled[-1]["v_TC_H"])
