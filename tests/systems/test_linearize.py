"""The dynamics FMU, linearised through FMI at station keeping, is the Clohessy-Wiltshire model."""

from __future__ import annotations

import control
import numpy as np
import pytest

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.controller import design
from rpo.systems.linearize import linearize_fmu

pytestmark = pytest.mark.fmu


def test_dynamics_fmu_linearisation_matches_cw(shipped):
    fmu = shipped("free_drift").component("dynamics").fmu
    n, dt = mean_motion(R_E + 500e3), 10.0
    hill_fixed = {"altitude_m": 500e3, "j2_on": False, "gyro_sigma": 0.0,
                  **{f"omega_IT_T0[{i}]": v for i, v in enumerate([0.0, 0.0, n], 1)},
                  **{f"omega_IC_C0[{i}]": v for i, v in enumerate([0.0, 0.0, n], 1)},
                  **{f"thrust_max[{i}]": 1.0 for i in (1, 2, 3)}}
    Phi, Gamma = linearize_fmu(fmu, hill_fixed, states=[("r_TC_H0", 3, 0.1), ("v_TC_H0", 3, 1e-3)],
                               inputs=[("F_C", 3, 1e-3)], outputs=["r_TC_H", "v_TC_H"],
                               x0=np.array([0.0, 18.0, 0.0, 0.0, 0.0, 0.0]), dt=dt)
    cw = control.c2d(design.cw_model(n, 3.59), dt, "zoh")
    # the same tolerance as the block's own linearisation (tests/blocks/controller): central
    # differences of a two-body propagation are exact to ~1e-12, the 18 m offset adds second-order
    # gravity ~1e-12 1/s^2, RK4 ~1e-10; 1e-8 is 1e-4 of the smallest CW term of Phi - I
    np.testing.assert_allclose(Phi, cw.A, atol=1e-8)
    np.testing.assert_allclose(Gamma, cw.B, atol=1e-8)
    assert abs(Phi[0, 0] - 1.0) > 1e-4  # the gravity-gradient term is really there
