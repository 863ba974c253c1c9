"""Image statistics for the stereo gates, and the check that flags glare.

Two jobs (issue 11, lighting), both on the left image of a pair:

* **Relative gates.** The dark-sky gate and StereoBM's texture threshold were
  absolute grey levels (8 DN, 10), set on the nominal, sun-lit target. A target
  lit by Earth albedo alone, or at a grazing angle, sits a decade lower and
  fell under them. The gates now follow the image's *bright level*
  ``B`` (the 99th percentile of the pixels above the sky's read noise,
  :func:`bright_level`): dark gate ``clip(dark_fraction * B, SKY_FLOOR_DN,
  dark_threshold)``, texture threshold ``texture_threshold * min(1, B /
  REFERENCE_DN)`` (texture sums scale with contrast). The configured values
  are upper bounds: a well-exposed image (B ~ 200 DN) keeps them exactly.
* **Glare.** The Sun in or near the field saturates a large area (its disk
  and bloom, :mod:`rpo.renderer.glare`); matching there gives a confident,
  wrong surface. A pair whose left or right image has more than
  ``max_saturated`` of its pixels at or above ``SATURATED_DN`` is refused
  (:class:`ImageQualityError`, a :class:`PortError`: the measurement reports
  it as unreliable and the filters coast).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rpo.blocks.errors import PortError
from rpo.blocks.estimator.stereo_config import StereoConfig

__all__ = ["REFERENCE_DN", "SATURATED_DN", "SKY_FLOOR_DN", "ImageQualityError", "bright_level",
           "check_glare", "relative_config", "saturated_fraction"]

SKY_FLOOR_DN = 4  # deep sky with 1 DN read noise stays <= 3 DN (noise tails cut at 3.5 sigma)
REFERENCE_DN = 128.0  # bright level (half scale) from which the configured thresholds hold unscaled
SATURATED_DN = 250


class ImageQualityError(PortError):
    """An image unusable for matching (glare: a large saturated area)."""


def bright_level(img: np.ndarray, percentile: float = 99.0) -> float:
    """Bright level of an image: a high percentile of its non-sky pixels.

    Parameters
    ----------
    img : (H, W) uint8 ndarray
        Grey image.
    percentile : float
        Percentile of the pixels at or above :data:`SKY_FLOOR_DN` [%].

    Returns
    -------
    float
        Grey level [DN]; 0 when no pixel is above the sky floor.
    """
    lit = img[img >= SKY_FLOOR_DN]
    return float(np.percentile(lit, percentile)) if lit.size else 0.0


def relative_config(left: np.ndarray, config: StereoConfig) -> StereoConfig:
    """The stereo configuration with gates relative to the left image's bright level.

    Parameters
    ----------
    left : (H, W) uint8 ndarray
        Left (reference) image.
    config : StereoConfig
        Configuration; ``dark_threshold``, ``texture_threshold`` and
        ``log_energy_min`` are the values for a bright level of
        :data:`REFERENCE_DN` and upper bounds.

    Returns
    -------
    StereoConfig
        ``config`` itself when ``config.relative_gates`` is False, else a copy
        with the scaled gates (module docstring).
    """
    if not config.relative_gates:
        return config
    bright = bright_level(left)
    scale = min(1.0, bright / REFERENCE_DN)
    dark = int(np.clip(round(config.dark_fraction * bright), min(SKY_FLOOR_DN, config.dark_threshold),
                       config.dark_threshold))
    texture = int(np.ceil(config.texture_threshold * scale))
    return dataclasses.replace(config, dark_threshold=dark, texture_threshold=texture,
                               log_energy_min=config.log_energy_min * scale)


def saturated_fraction(img: np.ndarray) -> float:
    """Share of the pixels at or above :data:`SATURATED_DN`."""
    return float(np.count_nonzero(img >= SATURATED_DN)) / max(img.size, 1)


def check_glare(left: np.ndarray, right: np.ndarray, max_saturated: float) -> None:
    """Refuse a pair with a large saturated area (the Sun or its glare in view).

    Parameters
    ----------
    left, right : (H, W) uint8 ndarray
        The pair.
    max_saturated : float
        Largest share of saturated pixels in either image, in [0, 1]
        (1: never refuse).

    Raises
    ------
    ImageQualityError
        Naming the image and its saturated share.
    """
    for name, img in (("img_left", left), ("img_right", right)):
        share = saturated_fraction(img)
        if share > max_saturated:
            raise ImageQualityError(f"{name}: {100 * share:.1f} % of the pixels saturated (>= {SATURATED_DN} DN; "
                                    f"limit {100 * max_saturated:.1f} %): Sun or glare in view")
