"""python-control design: CW model, linearised dynamics block, gains, settling."""

import math

import control
import numpy as np
import pytest

from rpo.blocks.controller import SPEC
from rpo.blocks.controller import design as d
from rpo.blocks.controller.design_sim import linearize_dynamics, simulate_offset

N = d.N_DESIGN


def test_cw_model_free_motion_matches_closed_form():
    sys = d.cw_model(N, 3.59)
    t = np.linspace(0.0, 3000.0, 301)
    x0 = 1.0  # radial offset, at rest: x = 4 - 3 cos nt, y = 6 (sin nt - nt)
    resp = control.initial_response(sys, T=t, X0=[x0, 0, 2.0, 0, 0, 0])
    nt = N * t
    np.testing.assert_allclose(resp.outputs[0], x0 * (4 - 3 * np.cos(nt)), atol=1e-6)
    np.testing.assert_allclose(resp.outputs[1], 6 * x0 * (np.sin(nt) - nt), atol=1e-5)
    np.testing.assert_allclose(resp.outputs[2], 2.0 * np.cos(nt), atol=1e-6)


def test_dynamics_block_linearisation_matches_cw():
    dt = 10.0
    Phi, Gamma = linearize_dynamics(dt)
    cw_d = control.c2d(d.cw_model(N, 3.59), dt, "zoh")
    # Tolerance: central differences on a two-body propagation are exact to
    # ~1e-12; the 18 m offset adds second-order gravity terms n^2 r/a ~ 1e-12
    # 1/s^2 and the RK4 sub-steps ~1e-10. 1e-8 is 1e-4 of the smallest CW
    # entry of Phi - I that matters (3 n^2 dt^2 / 2 = 1.8e-4).
    np.testing.assert_allclose(Phi, cw_d.A, atol=1e-8)
    np.testing.assert_allclose(Gamma, cw_d.B, atol=1e-8)
    assert abs(Phi[0, 0] - 1.0) > 1e-4  # the gravity-gradient term is really there


def test_worked_example_gives_the_scenario_defaults():
    params = d.worked_example()
    defaults = SPEC.resolve_params()
    for name, value in params.items():
        np.testing.assert_allclose(defaults[name], value, rtol=1e-9, err_msg=name)
    # the limits the design promised
    assert params["alpha_p"] * params["m_C"] <= 0.9 * params["thr_F_max"]
    assert params["alpha_a"] * max(params["I_C"]) <= 0.9 * params["T_max"][0]


def test_linear_region_poles_and_margins():
    res = d.analyse(SPEC.resolve_params(), N)
    # double poles at -p; CW and the transport term move them by O(n)
    np.testing.assert_allclose(res["pos_poles"].real, -0.1, atol=2 * N)
    np.testing.assert_allclose(np.abs(res["att_poles"]), 0.3, atol=0.01)
    for gm, pm, wc in res["pos_margins"] + res["att_margins"]:
        assert pm > 60.0 and wc > 0
    # the loop tolerates the 0.1 s sample-and-hold: discrete poles stay within 10 %
    np.testing.assert_allclose(res["pos_poles_discrete_as_s"].real, -0.1, rtol=0.1)


def test_linear_region_formula_of_eq6():
    params = SPEC.resolve_params()
    K = d.position_gain(params)
    # F = -(alpha m / eps)(v + k r): K = c [k I, I]
    c = params["alpha_p"] * params["m_C"] / params["eps_p"]
    np.testing.assert_allclose(K[:, :3], c * params["k_p"] * np.eye(3))
    np.testing.assert_allclose(K[:, 3:], c * np.eye(3))
    assert d.X_2PC == pytest.approx(5.8339, abs=1e-4)
    assert (1 + d.X_2PC) * math.exp(-d.X_2PC) == pytest.approx(0.02)


@pytest.mark.parametrize("which", ["position", "attitude"])
def test_predicted_settling_matches_simulation(which):
    params = SPEC.resolve_params()
    res = d.analyse(params, N)
    sim = simulate_offset(params, which)
    predicted = res["pos_settling_s" if which == "position" else "att_settling_s"]
    assert sim["settling_s"] == pytest.approx(predicted, rel=0.2)
    # and the requirement of the worked example is met
    assert sim["settling_s"] <= (60.0 if which == "position" else 20.0)
