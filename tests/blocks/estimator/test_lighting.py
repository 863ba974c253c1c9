"""The estimator's measurement under hard lighting, against the rendered ground truth.

Sun behind the target (the visible faces lit by Earth albedo only), a grazing
Sun, and the Sun in the field of view; the camera's auto-exposure and the
stereo's relative gates (issue 11, lighting). Every pair is rendered at a
known pose and measured from a prediction 2.7 deg and 0.25 m off it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.frames import angle_between
from rpo.renderer.lighting import Sensor
from rpo.renderer.render import Renderer

R_TRUE = np.array([0.3, -18.2, -0.2])
Q_TRUE = Rotation.from_euler("xyz", [6, -4, 8], degrees=True).as_quat()
Q0 = (Rotation.from_rotvec(np.radians([2.0, -1.0, 1.5])) * Rotation.from_quat(Q_TRUE)).as_quat()
R0 = R_TRUE + np.array([0.1, 0.2, -0.1])
SUNS = {  # direction toward the Sun in {C}; the boresight is -Y_C
    "backlit_28deg": [0.45, -1.0, 0.3],  # behind the target, 28 deg off the boresight
    "backlit_38deg": [0.6, -1.0, 0.5],
    "grazing": [1.0, 0.05, 0.2],  # 87 deg from the camera's side: the faces lit edge-on
    "in_view": [0.2, -1.0, 0.15],  # 14 deg off the boresight, beside the target
}


@pytest.fixture(scope="module")
def pipe():
    return VisionEstimatorBlock().pipeline


def _render(name, auto):
    ren = Renderer(sensor=Sensor(auto_exposure=auto))
    sun = np.asarray(SUNS[name], float)
    return ren.render(R_TRUE, Q_TRUE, sun / np.linalg.norm(sun))


def _errors(m):
    return np.linalg.norm(m.r_CT_C - R_TRUE), np.degrees(angle_between(m.q_TC, Q_TRUE))


@pytest.mark.parametrize("name", ["backlit_28deg", "backlit_38deg", "grazing"])
def test_auto_exposure_gives_a_reliable_pose(pipe, name):
    fr = _render(name, auto=True)
    m = pipe.measure(5.0, fr.left, fr.right, Q0, R0)
    dr, datt = _errors(m)
    # measured: 1100-1600 points, 0.05-0.07 m, 0.3-2.3 deg (the prediction was 0.25 m, 2.7 deg off)
    assert m.ok and m.n_points >= 500, m.reason
    assert dr <= 0.15 and datt <= 3.0, (dr, datt)


@pytest.mark.parametrize("name", ["backlit_28deg", "backlit_38deg"])
def test_fixed_exposure_fails_backlit_and_relative_gates_recover_points(pipe, name):
    fr = _render(name, auto=False)
    assert fr.exposure == Sensor().exposure
    counts = {}
    for relative in (False, True):
        p = dataclasses.replace(pipe.stereo, relative_gates=relative)
        m = VisionEstimatorBlock().pipeline
        m.stereo = p
        counts[relative] = m.measure(5.0, fr.left, fr.right, Q0, R0)
    # the failure: the albedo-lit faces sit under the absolute 8 DN gate, too few points
    assert not counts[False].ok and counts[False].n_points < 30
    # measured 84-91 points with the gates at the image's bright level (9 and 13 without)
    assert counts[True].n_points >= 5 * max(counts[False].n_points, 1), (counts[False].n_points,
                                                                          counts[True].n_points)


@pytest.mark.parametrize("auto", [False, True])
def test_sun_in_view_is_flagged_not_a_confident_pose(pipe, auto):
    fr = _render("in_view", auto)
    assert fr.sun_in_fov
    m = pipe.measure(5.0, fr.left, fr.right, Q0, R0)
    assert not m.ok and "saturated" in m.reason and "Sun or glare" in m.reason
    # an unreliable measurement carries the prediction, which the filters ignore
    np.testing.assert_array_equal(m.q_TC, Q0)
    np.testing.assert_array_equal(m.r_CT_C, R0)
