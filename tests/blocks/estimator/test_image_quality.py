"""Relative stereo gates and the glare check, on synthetic images with known statistics."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.errors import PortError
from rpo.blocks.estimator.image_quality import (REFERENCE_DN, SKY_FLOOR_DN, ImageQualityError, bright_level,
                                                check_glare, relative_config)
from rpo.blocks.estimator.stereo_config import StereoConfig


def _image(top: int, n_target: int = 5000, seed: int = 0) -> np.ndarray:
    """Sky of 0-3 DN and a target with grey levels uniform in 20..top."""
    rng = np.random.default_rng(seed)
    img = rng.integers(0, SKY_FLOOR_DN, (120, 160)).astype(np.uint8)
    flat = img.reshape(-1)
    flat[:n_target] = np.linspace(min(20, top), top, n_target).astype(np.uint8)
    return img


def test_bright_level_ignores_the_sky():
    img = _image(200)
    expected = np.percentile(np.linspace(20, 200, 5000).astype(np.uint8), 99)
    assert bright_level(img) == pytest.approx(expected)
    assert bright_level(np.full((10, 10), SKY_FLOOR_DN - 1, np.uint8)) == 0.0


def test_well_exposed_image_keeps_the_configured_gates():
    cfg = StereoConfig()
    eff = relative_config(_image(200), cfg)
    assert (eff.dark_threshold, eff.texture_threshold, eff.log_energy_min) == (8, 10, 0.0)


def test_dim_image_scales_the_gates_down_to_the_sky_floor():
    cfg = StereoConfig(log_energy_min=2.0)
    img = _image(40)  # bright level ~40 DN: a target lit by Earth albedo at a fixed exposure
    b = bright_level(img)
    eff = relative_config(img, cfg)
    assert eff.dark_threshold == max(SKY_FLOOR_DN, round(cfg.dark_fraction * b)) == SKY_FLOOR_DN
    assert eff.texture_threshold == int(np.ceil(10 * b / REFERENCE_DN)) < 10
    assert eff.log_energy_min == pytest.approx(2.0 * b / REFERENCE_DN)
    assert relative_config(img, StereoConfig(relative_gates=False)) == StereoConfig(relative_gates=False)


def test_glare_check_names_the_image_and_its_saturated_share():
    left, right = _image(200), _image(200)
    check_glare(left, right, 0.01)  # nothing saturated: passes
    right[:20, :40] = 255  # 800 / 19200 px = 4.2 %
    with pytest.raises(ImageQualityError, match=r"img_right: 4\.2 % of the pixels saturated") as info:
        check_glare(left, right, 0.01)
    assert isinstance(info.value, PortError)  # the measurement reports it as an unusable image
    check_glare(left, right, 1.0)  # 1: never refuse
