"""The position loop about a rotating reference against rigid rotation and the design loop."""

import math

import control
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.controller.design import position_loop
from rpo.blocks.controller.design_rotating import margins_vs_spin, rotating_model
from rpo.blocks.controller.spec import SPEC

P = {p.name: p.default_value() for p in SPEC.params}
DEG = math.pi / 180.0


def test_free_point_at_rest_in_I_turns_backwards_in_T():
    w = np.array([0.01, -0.02, 0.015])
    x0 = np.array([1.0, 18.0, -2.0])
    v0 = -np.cross(w, x0)  # at rest in {I}: its {T}-frame velocity is -w x x
    t = np.linspace(0.0, 200.0, 401)
    resp = control.initial_response(rotating_model(w, 3.59), T=t, X0=np.concatenate([x0, v0]))
    # {T} turns at w, so the fixed point turns at -w in {T} coordinates (rigid rotation)
    expected = np.array([Rotation.from_rotvec(-w * tk).apply(x0) for tk in t])
    np.testing.assert_allclose(resp.outputs[:3].T, expected, rtol=0, atol=1e-6)


def test_margins_at_rest_are_the_design_loops():
    row = margins_vs_spin(P, [0.0])[0]
    gm, pm, _, wc = control.margin(position_loop(P, 0.0, "x").L)
    assert row["phase_margin"] == pytest.approx(pm, rel=1e-9)
    assert row["crossover"] == pytest.approx(wc, rel=1e-9)
    assert row["phase_margin"] == pytest.approx(76.35, abs=0.01)


def test_spin_shifts_poles_only_in_frequency_and_trims_the_delay_margin():
    rows = margins_vs_spin(P, [0.0, 1.0 * DEG, 5.0 * DEG, 20.0 * DEG])
    # the law is the inertial loop seen from {T}: real parts stay at the design's -0.1 1/s
    np.testing.assert_allclose([r["max_real_pole"] for r in rows], -0.1, atol=1e-6)
    dm = [r["delay_margin"] for r in rows]
    assert dm[1] == pytest.approx(dm[0], rel=0.01)  # 1 deg/s: no change that matters (6.47 s)
    assert dm[3] < 0.7 * dm[0]  # 20 deg/s: 4.0 s
    # about the spin axis (Y_T) the thruster loop does not see the Coriolis coupling at all
    along = margins_vs_spin(P, [20.0 * DEG], channel=1)[0]
    assert along["phase_margin"] == pytest.approx(rows[0]["phase_margin"], rel=1e-6)


def test_rotating_frame_pd_without_the_w_cross_r_term_goes_unstable_at_sqrt_c_kp():
    c = P["alpha_p"] / P["eps_p"]
    w_crit = math.sqrt(c * P["k_p"])  # 0.1 rad/s = 5.7 deg/s
    below, above = margins_vs_spin(P, [0.9 * w_crit, 1.1 * w_crit], inertial_velocity=False)
    assert below["max_real_pole"] < 0.0 < above["max_real_pole"]
