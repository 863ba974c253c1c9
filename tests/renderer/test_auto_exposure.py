"""Auto-exposure: the metering law, and rendered pictures of a backlit target.

References: the law's own definition on synthetic radiance (a percentile
mapped to a grey level, limits, rate limit), and the renderer's linearity: with
no read noise, a picture at exposure e2 is the picture at e1 scaled by e2 / e1
(up to 8-bit rounding) wherever neither saturates.
"""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.errors import ParameterError
from rpo.blocks.frames import IDENTITY_Q
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.block import CameraBlock
from rpo.renderer.lighting import Sensor, metered_exposure
from rpo.renderer.render import Renderer

SMALL = StereoRig(160, 120, 35.0, 0.4)  # fast: the law does not depend on the image size
R_18 = np.array([0.0, -18.0, 0.0])
BACKLIT_C = np.array([0.45, -1.0, 0.3]) / np.linalg.norm([0.45, -1.0, 0.3])  # Sun behind the target, 28 deg off
FRONT_C = np.array([0.3, 1.0, 0.5]) / np.linalg.norm([0.3, 1.0, 0.5])


def test_law_maps_the_percentile_to_the_target_grey_level():
    rad = np.linspace(0.0, 0.1, 9999).reshape(101, 99)
    window = np.ones_like(rad, bool)
    window[:10] = False  # pixels outside the window do not count
    e = metered_exposure(rad, window, Sensor(auto_exposure=True, ae_percentile=99.0, ae_target_dn=200.0), None)
    level = np.percentile(rad[window], 99.0)
    np.testing.assert_allclose(255.0 * e * level, 200.0, rtol=1e-12)


@pytest.mark.parametrize("previous,expected", [(None, 50.0), (2.0, 8.0), (40.0, 50.0)])
def test_law_respects_the_limits_and_the_rate_limit(previous, expected):
    rad = np.full((8, 8), 1e-4)  # wants 200 / 255 / 1e-4 = 7843
    s = Sensor(auto_exposure=True, exposure_max=50.0, ae_max_step=4.0)
    assert metered_exposure(rad, np.ones((8, 8), bool), s, previous) == pytest.approx(expected)


def test_law_without_auto_exposure_or_without_target():
    rad = np.full((8, 8), 0.5)
    assert metered_exposure(rad, np.ones((8, 8), bool), Sensor(exposure=0.7), 3.0) == 0.7
    s = Sensor(auto_exposure=True)
    assert metered_exposure(rad, np.zeros((8, 8), bool), s, 3.0) == 3.0  # no target: keep
    assert metered_exposure(rad, np.zeros((8, 8), bool), s, None) == s.exposure


def test_sensor_rejects_bad_settings():
    with pytest.raises(ParameterError, match="exposure_min"):
        Sensor(exposure_min=2.0, exposure_max=1.0)
    with pytest.raises(ParameterError, match="ae_max_step"):
        Sensor(ae_max_step=0.5)


def test_backlit_target_is_exposed_to_the_target_level_and_scales_linearly():
    fixed = Renderer(rig=SMALL, sensor=Sensor(read_noise=0.0)).render(R_18, IDENTITY_Q, BACKLIT_C)
    auto = Renderer(rig=SMALL, sensor=Sensor(read_noise=0.0, auto_exposure=True)).render(R_18, IDENTITY_Q, BACKLIT_C)
    # lit by Earth albedo only: the fixed exposure leaves the target near the old 8 DN dark gate
    assert np.percentile(fixed.left[fixed.mask], 99) < 20
    assert auto.exposure > 10 * fixed.exposure
    assert abs(np.percentile(auto.left[auto.mask], 99) - 200.0) <= 3.0  # the metered level, 8-bit rounding
    ratio = auto.exposure / fixed.exposure
    k = fixed.mask & (fixed.left > 2) & (auto.left < 255)
    # linear sensor: each pixel's grey level scales with the exposure (rounding: 0.5 DN each side)
    np.testing.assert_allclose(auto.left[k], fixed.left[k] * ratio, atol=0.5 * ratio + 0.5)
    np.testing.assert_array_equal(auto.mask, fixed.mask)


def test_exposure_follows_the_scene_within_the_rate_limit():
    ren = Renderer(rig=SMALL, sensor=Sensor(auto_exposure=True, ae_max_step=2.0))
    front = ren.render(R_18, IDENTITY_Q, FRONT_C).exposure
    back = [ren.render(R_18, IDENTITY_Q, BACKLIT_C, frame=k).exposure for k in range(1, 6)]
    ratios = np.array([back[0] / front] + [b / a for a, b in zip(back, back[1:])])
    assert np.all(ratios <= 2.0 + 1e-9) and ratios[0] == pytest.approx(2.0)  # limited while far off
    ren.reset()
    settled = ren.render(R_18, IDENTITY_Q, BACKLIT_C, frame=9).exposure  # metered afresh
    assert back[-1] == pytest.approx(settled)  # converged after a few pictures


def test_camera_block_reports_the_exposure_and_can_switch_auto_exposure_off():
    u = {"r_CT_C": R_18, "q_TC": IDENTITY_Q, "sun_C": BACKLIT_C}
    small = {"width": 160, "height": 120}
    off = CameraBlock({**small, "auto_exposure": False, "exposure": 0.8}).initialize(0.0, u)
    assert off["exposure_used"] == 0.8
    cam = CameraBlock({**small, "auto_exposure": True})
    on = cam.initialize(0.0, u)
    assert on["exposure_used"] == cam.last_frame.exposure and on["exposure_used"] > 8.0
