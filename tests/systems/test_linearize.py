"""The dynamics FMU, linearised through FMI at station keeping, is the Clohessy-Wiltshire model."""

from __future__ import annotations

import control
import numpy as np
import pytest

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.controller import design
from rpo.errors import RpoError
from rpo.systems.errors import OperatingPointError
from rpo.systems.linearize import STATION_KEEPING, OperatingPoint, flat_params, linearize_fmu, missing_parameters

N = mean_motion(R_E + 500e3)
#: the CW point: circular 500 km orbit without J2, target and chaser turning with {H}
HILL_FIXED = {"altitude_m": 500e3, "ecc": 0.0, "j2_on": False, "gyro_sigma": 0.0,
              "omega_IT_T0": [0.0, 0.0, N], "omega_IC_C0": [0.0, 0.0, N], "thrust_max": [1.0, 1.0, 1.0]}


@pytest.mark.fmu
def test_dynamics_fmu_linearisation_matches_cw(shipped):
    fmu = shipped("free_drift").component("dynamics").fmu
    Phi, Gamma = linearize_fmu(fmu, HILL_FIXED, STATION_KEEPING)
    cw = control.c2d(design.cw_model(N, 3.59), STATION_KEEPING.dt, "zoh")
    # the same tolerance as the block's own linearisation (tests/blocks/controller): central
    # differences of a two-body propagation are exact to ~1e-12, the 18 m offset adds second-order
    # gravity ~1e-12 1/s^2, RK4 ~1e-10; 1e-8 is 1e-4 of the smallest CW term of Phi - I
    np.testing.assert_allclose(Phi, cw.A, atol=1e-8)
    np.testing.assert_allclose(Gamma, cw.B, atol=1e-8)
    assert abs(Phi[0, 0] - 1.0) > 1e-4  # the gravity-gradient term is really there


@pytest.mark.fmu
@pytest.mark.parametrize("left_out", ["omega_IC_C0", "altitude_m", "j2_on"])
def test_linearize_fmu_refuses_a_missing_operating_point_parameter(shipped, left_out):
    fmu = shipped("free_drift").component("dynamics").fmu
    params = {k: v for k, v in HILL_FIXED.items() if k != left_out}
    with pytest.raises(OperatingPointError) as err:
        linearize_fmu(fmu, params, STATION_KEEPING)
    message = str(err.value)
    assert isinstance(err.value, RpoError) and "\n" not in message
    assert f"linearize {fmu.name}: {left_out}" in message and "not given" in message
    assert err.value.problems == [p for p in err.value.problems if left_out in p]  # only that one


@pytest.mark.fmu
def test_linearize_fmu_refuses_unknown_names_and_its_own_requirements(shipped):
    fmu = shipped("free_drift").component("dynamics").fmu
    point = OperatingPoint(states=(("r_TC_H9", 3, 0.1),), inputs=(), outputs=("r_TC_H",), x0=(0.0, 18.0, 0.0),
                           dt=1.0, requires=("q_CT0",))
    with pytest.raises(OperatingPointError, match=r"q_CT0\[1\.\.4\] not given .*; r_TC_H9: no such variable"):
        linearize_fmu(fmu, HILL_FIXED, point)


def test_missing_parameters_needs_every_element_of_a_vector():
    names = {"a": 0, "v[1]": 0, "v[2]": 0, "v[3]": 0}
    assert missing_parameters(names, {"a": 1.0, "v[1]": 0.0, "v[2]": 0.0, "v[3]": 0.0}, ["a", "v"]) == []
    assert missing_parameters(names, {"v[1]": 0.0, "v[3]": 0.0}, ["a", "v"]) == ["a not given", "v[1..3] not given"]
    assert missing_parameters(names, {}, ["w"]) == ["w: no such variable in the FMU"]


def test_flat_params_spreads_lists_over_fmi_elements():
    assert flat_params({"v": [1.0, 2.0], "j2_on": False}) == {"v[1]": 1.0, "v[2]": 2.0, "j2_on": False}
