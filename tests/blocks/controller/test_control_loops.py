"""Named linear models and the loop, sensitivity and complementary-sensitivity functions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from rpo.blocks.controller import SPEC
from rpo.blocks.controller import design as d
from rpo.blocks.errors import ParameterError

N = d.N_DESIGN
W = np.logspace(-4, 1, 11)  # [rad/s]: from below the orbit rate to 30x the position crossover


def cw_stm(n: float, t: float) -> dict:
    """Closed-form Clohessy-Wiltshire state transition, by (row, column) state name."""
    s, c = np.sin(n * t), np.cos(n * t)
    return {
        ("x", "x"): 4 - 3 * c, ("x", "vx"): s / n, ("x", "vy"): 2 * (1 - c) / n,
        ("y", "x"): 6 * (s - n * t), ("y", "y"): 1.0, ("y", "vx"): -2 * (1 - c) / n,
        ("y", "vy"): (4 * s - 3 * n * t) / n,
        ("z", "z"): c, ("z", "vz"): s / n,
        ("vx", "x"): 3 * n * s, ("vx", "vx"): c, ("vx", "vy"): 2 * s,
        ("vy", "x"): -6 * n * (1 - c), ("vy", "vx"): -2 * s, ("vy", "vy"): 4 * c - 3,
        ("vz", "z"): -n * s, ("vz", "vz"): c,
    }


def test_cw_model_signals_are_named_after_the_hill_frame():
    sys = d.cw_model(N, 3.59)
    assert sys.name == "cw"
    assert sys.state_labels == ["x", "y", "z", "vx", "vy", "vz"]
    assert sys.output_labels == sys.state_labels
    assert sys.input_labels == ["F_x", "F_y", "F_z"]
    att = d.attitude_model([0.04, 0.035, 0.045])
    assert att.state_labels[:3] == ["phi_x", "phi_y", "phi_z"] and att.input_labels == ["T_x", "T_y", "T_z"]


@pytest.mark.parametrize("t", [10.0, 600.0, 2000.0])
def test_cw_a_matrix_generates_the_closed_form_cw_transition(t):
    sys = d.cw_model(N, 3.59)
    idx = {name: i for i, name in enumerate(sys.state_labels)}
    expected = np.zeros((6, 6))
    for (row, col), value in cw_stm(N, t).items():
        expected[idx[row], idx[col]] = value
    # expm of a 6x6 with entries ~1e-3 is good to ~1e-13 relative; 1e-9 absolute on entries up to 1e4
    np.testing.assert_allclose(expm(sys.A * t), expected, rtol=1e-9, atol=1e-9)
    inputs = {name: j for j, name in enumerate(sys.input_labels)}
    B = np.zeros((6, 3))
    for axis in "xyz":
        B[idx[f"v{axis}"], inputs[f"F_{axis}"]] = 1.0 / 3.59  # F = m a, each force on its own velocity
    np.testing.assert_array_equal(sys.B, B)


def test_closed_loops_keep_the_plant_names():
    res = d.analyse(SPEC.resolve_params(), N)
    assert res["pos_cl"].state_labels == ["x", "y", "z", "vx", "vy", "vz"]
    assert res["pos_cl"].input_labels == ["F_x", "F_y", "F_z"]
    assert res["att_cl"].output_labels[3:] == ["omega_x", "omega_y", "omega_z"]


@pytest.mark.parametrize("loop", ["position", "attitude"])
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_sensitivity_plus_complementary_is_one(loop, axis):
    params = SPEC.resolve_params()
    tf = d.position_loop(params, N, axis) if loop == "position" else d.attitude_loop(params, axis)
    s = 1j * W
    L, S, T = tf.L(s), tf.S(s), tf.T(s)
    np.testing.assert_allclose(S + T, 1.0, atol=1e-9)  # round-off on |S|, |T| up to ~1e3 at low frequency
    np.testing.assert_allclose(S * (1 + L), 1.0, atol=1e-9)
    assert np.abs(S[0]) < 1e-2  # high loop gain well below the crossover: disturbances rejected
    assert np.abs(S[-1]) > 0.9  # little loop gain well above it


def test_loop_transfers_match_the_pd_laws_in_closed_form():
    p = SPEC.resolve_params()
    s = 1j * W
    # z: decoupled from x, y; z'' = -n^2 z + F/m, F = -(alpha_p m / eps_p)(k_p z + z')
    c_p = p["alpha_p"] / p["eps_p"]
    np.testing.assert_allclose(d.position_loop(p, N, "z").L(s), c_p * (p["k_p"] + s) / (s ** 2 + N ** 2), rtol=1e-9)
    # attitude: phi'' = T/I, T = -(alpha_a I / eps_a)(k_a1 phi/2 + phi'), I cancels
    c_a = p["alpha_a"] / p["eps_a"]
    np.testing.assert_allclose(d.attitude_loop(p, "y").L(s), c_a * (p["k_a1"] / 2 + s) / s ** 2, rtol=1e-9)


def test_sensitivity_poles_are_the_closed_loop_poles_of_the_analysis():
    p = SPEC.resolve_params()
    res = d.analyse(p, N)
    for axis in "xyz":
        for tf, poles in ((d.position_loop(p, N, axis), res["pos_poles"]),
                          (d.attitude_loop(p, axis), res["att_poles"])):
            # same A - B K; the defective double poles split by ~sqrt(eps) in eigvals, hence 1e-6
            np.testing.assert_allclose(np.sort_complex(tf.S.poles()), poles, atol=1e-6)
            np.testing.assert_allclose(np.sort_complex(tf.T.poles()), poles, atol=1e-6)
    assert np.all(res["pos_poles"].real < 0) and np.all(res["att_poles"].real < 0)


def test_loop_names_and_margins_agree():
    p = SPEC.resolve_params()
    tf = d.position_loop(p, N, "y")
    assert (tf.L.name, tf.S.name, tf.T.name) == ("L_pos_y", "S_pos_y", "T_pos_y")
    assert tf.L.input_labels == ["F_y"] and tf.S.input_labels == ["d_F_y"] and tf.T.output_labels == ["F_y_fb"]
    _, pm, wc = d.loop_margins(d.cw_model(N, p["m_C"]), d.position_gain(p, N), 1)
    assert abs(tf.L(1j * wc)) == pytest.approx(1.0, rel=1e-6)  # |L| = 1 at the crossover
    assert 180.0 + np.degrees(np.angle(tf.L(1j * wc))) == pytest.approx(pm, abs=1e-6)


def test_loop_refuses_an_unknown_axis():
    with pytest.raises(ParameterError, match="axis='w'"):
        d.position_loop(SPEC.resolve_params(), N, "w")
