"""The worked example of docs/new-block.md: the sun sensor block, alone and as an FMU in a system."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.errors import ParameterError
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "new_block"
sys.path.insert(0, str(EXAMPLE))  # the example is a folder of scripts, not a package

from rpo_example_sunsensor import SPEC, SunSensorBlock, measure  # noqa: E402
import rpo_example_sunsensor_system as example  # noqa: E402


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between unit vectors by atan2 (an independent formula from the block's cosine test)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _block(**params) -> SunSensorBlock:
    return SunSensorBlock({"sigma": 0.0, **params})


def test_reading_is_the_rotated_sun_inside_the_fov_and_zero_outside():
    rng = np.random.default_rng(1)
    fov = math.radians(50.0)
    block = _block(fov_half_angle=fov, boresight_C=[0.0, 2.0, 0.0])  # normalised by the block
    q_CI = Rotation.random(400, random_state=2).as_quat()
    sun_I = rng.normal(size=3)
    sun_I /= np.linalg.norm(sun_I)
    sun_C = Rotation.from_quat(q_CI).as_matrix() @ sun_I  # D_CI sun_I, scipy's convention (conventions.md)
    off_axis = _angle(sun_C, np.array([0.0, 1.0, 0.0]))
    clear = np.abs(off_axis - fov) > 1e-9  # leave the exact edge to the next test
    inside = off_axis <= fov
    assert 20 < inside.sum() < 380  # both cases exercised
    for s, seen in zip(sun_C[clear], inside[clear]):
        y = block.step(0.0, 0.1, {"sun_C": s})
        assert y["sun_valid"] is bool(seen)
        np.testing.assert_allclose(y["sun_meas_C"], s if seen else np.zeros(3), rtol=0, atol=1e-12)


@pytest.mark.parametrize("offset, seen", [(-1e-6, True), (1e-6, False)])
def test_fov_edge(offset, seen):
    fov = math.radians(30.0)
    a = fov + offset
    y = _block(fov_half_angle=fov).step(0.0, 0.1, {"sun_C": np.array([math.sin(a), math.cos(a), 0.0])})
    assert y["sun_valid"] is seen
    assert bool(np.linalg.norm(y["sun_meas_C"]) > 0) is seen


def test_no_sun_input_is_not_seen():
    # zeros: what a master hands over before the dynamics has published
    y = _block().initialize(0.0, {"sun_C": np.zeros(3)})
    assert y == {"sun_meas_C": pytest.approx(np.zeros(3)), "sun_valid": False}


def test_noise_tilt_has_the_declared_sigma():
    sigma, n = 0.01, 4000
    block = SunSensorBlock({"sigma": sigma, "seed": 7})
    true = np.array([0.3, 0.9, -0.2]) / np.linalg.norm([0.3, 0.9, -0.2])
    block.initialize(0.0, {"sun_C": true})
    meas = np.array([block.step(0.1 * k, 0.1, {"sun_C": true})["sun_meas_C"] for k in range(n)])
    np.testing.assert_allclose(np.linalg.norm(meas, axis=1), 1.0, rtol=0, atol=1e-12)
    tilt = _angle(meas, true)
    # two axes of sigma: E[tilt^2] = 2 sigma^2 (small angles); the sample mean of a chi2(2)
    # has a relative standard error 1/sqrt(n) = 1.6 %, so 5 % is a 3-sigma band
    np.testing.assert_allclose(np.mean(tilt**2), 2 * sigma**2, rtol=0.05)
    # unbiased: the mean reading points along the truth to well under sigma
    assert _angle(meas.mean(axis=0) / np.linalg.norm(meas.mean(axis=0)), true) < sigma / 10


def test_noise_is_replayed_by_seed_and_reset_by_initialize():
    u = {"sun_C": np.array([0.0, 1.0, 0.0])}
    a, b, c = (SunSensorBlock({"seed": s}) for s in (3, 3, 4))
    ya = [a.initialize(0.0, u)["sun_meas_C"], a.step(0.0, 0.1, u)["sun_meas_C"]]
    yb = [b.initialize(0.0, u)["sun_meas_C"], b.step(0.0, 0.1, u)["sun_meas_C"]]
    np.testing.assert_array_equal(ya, yb)
    assert not np.allclose(c.initialize(0.0, u)["sun_meas_C"], ya[0])
    np.testing.assert_array_equal(a.initialize(0.0, u)["sun_meas_C"], ya[0])


def test_bad_parameters_are_one_error_naming_each():
    with pytest.raises(ParameterError, match=r"fov_half_angle must be <= 3.14.*sigma must be >= 0.0"):
        SunSensorBlock({"fov_half_angle": 4.0, "sigma": -1.0})
    with pytest.raises(ParameterError, match=r"boresight_C must be non-zero, got \[0.0, 0.0, 0.0\]"):
        SunSensorBlock({"boresight_C": [0.0, 0.0, 0.0]})


def test_measure_draws_no_noise_when_not_seen():
    params = SunSensorBlock({"sigma": 0.01}).params
    rng = np.random.default_rng(0)
    measure(np.array([0.0, -1.0, 0.0]), params, rng)  # behind the sensor
    assert rng.standard_normal() == np.random.default_rng(0).standard_normal()


def test_spec_declares_the_ports_the_system_connects():
    assert [p.name for p in SPEC.inputs] == ["sun_C"]
    assert "| output | `sun_valid` | boolean |" in SPEC.markdown_table()


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return example.build(tmp_path_factory.mktemp("sunsensor_fmus"))


@pytest.mark.fmu
def test_built_fmu_in_a_10_s_run_reads_the_dynamics_sun(fmus):
    structure = example.sun_sensor_system(fmus, sigma=0.0, stop_time=10.0)
    samples = simulate_system(structure, RunOptions(record=example.RECORD)).samples
    t = samples["time"]
    assert t[-1] == pytest.approx(10.0) and len(t) == 101
    q_CI, q_HI = example.columns(samples, "dynamics.q_CI", 4), example.columns(samples, "dynamics.q_HI", 4)
    # reference: the Sun is fixed in {I}; the dynamics starts it along +Y_H (sun_H0 default)
    sun_I = Rotation.from_quat(q_HI[0]).as_matrix().T @ np.array([0.0, 1.0, 0.0])
    expected = Rotation.from_quat(q_CI).as_matrix() @ sun_I  # D_CI(t) sun_I, per row
    valid = samples["sunsensor.sun_valid"] > 0.5
    meas = example.columns(samples, "sunsensor.sun_meas_C", 3)
    # Gauss-Seidel: the dynamics steps first in each tick, so the reading at t is of sun_C(t)
    np.testing.assert_allclose(meas[valid], expected[valid], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(meas[~valid], 0.0)
    np.testing.assert_array_equal(valid, _angle(expected, np.array([0.0, 1.0, 0.0])) <= example.FOV_HALF_ANGLE)
    # torque-free spin about Z_C from {C} = {H}: sun_C = (sin wt, cos wt, 0); leaves 45 deg at 5.24 s
    w = example.SPIN_RATE
    np.testing.assert_allclose(expected, np.column_stack([np.sin(w * t), np.cos(w * t), 0 * t]), atol=1e-6)
    assert t[valid][-1] == pytest.approx(5.2) and t[~valid][0] == pytest.approx(5.3)
