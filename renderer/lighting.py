"""Light and sensor settings: collimated sun, weak Earth albedo, exposure, noise.

The exposure is fixed or metered per picture (auto-exposure,
:func:`metered_exposure`); the Sun itself in or near the field of view is
drawn by :mod:`rpo.renderer.glare`.

Radiance is relative: a white Lambertian face lit head-on by the sun has
radiance 1. The Earth albedo is a weak uniform diffuse term (the camera block
has no Earth direction among its inputs; a uniform term is the isotropic
average of a diffuse Earth). Background (deep space) radiance is 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rpo.blocks.errors import ParameterError, PortError
from rpo.blocks.frames import dcm


@dataclass(frozen=True)
class Lighting:
    """Scene light.

    Parameters
    ----------
    earth_albedo : float
        Uniform diffuse irradiance from the Earth, relative to the sun's (>= 0).
    shadow_map : int
        Shadow-map size [texels] (square, orthographic along the sun).
    shadow_bias : float
        Depth bias of the shadow test [m] (against self-shadow acne).
    sun_bloom : float
        Glare of the Sun in the image 1 deg from its centre, relative radiance
        (>= 0; falls as the inverse square of the angle, :mod:`rpo.renderer.glare`).
    flare_deg : float
        The Sun still flares this far outside the field of view [deg] (the
        sunshade's cut-off), >= 0.
    """

    earth_albedo: float = 0.04
    shadow_map: int = 1024
    shadow_bias: float = 0.04
    sun_bloom: float = 4.0
    flare_deg: float = 5.0

    def __post_init__(self) -> None:
        if not self.earth_albedo >= 0:
            raise ParameterError(f"Lighting: earth_albedo must be >= 0, got {self.earth_albedo!r}")
        if self.shadow_map < 16:
            raise ParameterError(f"Lighting: shadow_map must be >= 16 texels, got {self.shadow_map!r}")
        if not (self.sun_bloom >= 0 and self.flare_deg >= 0):
            raise ParameterError(f"Lighting: sun_bloom and flare_deg must be >= 0, got {self.sun_bloom!r}, "
                                 f"{self.flare_deg!r}")


@dataclass(frozen=True)
class Sensor:
    """Camera electronics: ``DN = 255 * exposure * radiance + N(0, read_noise)``.

    With ``auto_exposure`` the exposure of each picture is metered
    (:func:`metered_exposure`): the ``ae_percentile`` of the target's
    radiance is mapped to ``ae_target_dn``, within ``[exposure_min,
    exposure_max]`` and at most a factor ``ae_max_step`` from the previous
    picture's. Both cameras share it (the matcher compares their grey levels).
    The read noise does not scale with the exposure (it is read-out noise), so
    a longer exposure of a dim target raises its signal-to-noise ratio.

    Parameters
    ----------
    exposure : float
        Relative exposure (1: a white face lit head-on reaches 255 DN), > 0;
        with ``auto_exposure`` the exposure until the first metered picture.
    read_noise : float
        Read noise standard deviation [DN], >= 0.
    seed : int
        Noise seed; frame ``k`` of camera ``c`` uses the stream (seed, k, c).
    auto_exposure : bool
        Meter every picture (else ``exposure`` throughout).
    ae_target_dn : float
        Grey level the metered percentile is mapped to [DN], in (0, 255].
    ae_percentile : float
        Metered percentile of the target's radiance [%], in (0, 100].
    exposure_min, exposure_max : float
        Exposure limits of the auto-exposure, 0 < min <= max.
    ae_max_step : float
        Largest exposure ratio between successive pictures (>= 1; the first
        picture is metered without it: the camera settles before it).
    """

    exposure: float = 0.9
    read_noise: float = 1.0
    seed: int = 0
    auto_exposure: bool = False
    ae_target_dn: float = 200.0
    ae_percentile: float = 99.0
    exposure_min: float = 0.05
    exposure_max: float = 50.0
    ae_max_step: float = 4.0

    def __post_init__(self) -> None:
        problems = []
        if not self.exposure > 0:
            problems.append(f"exposure must be > 0, got {self.exposure!r}")
        if not self.read_noise >= 0:
            problems.append(f"read_noise must be >= 0 DN, got {self.read_noise!r}")
        if not 0 < self.ae_target_dn <= 255:
            problems.append(f"ae_target_dn must be in (0, 255] DN, got {self.ae_target_dn!r}")
        if not 0 < self.ae_percentile <= 100:
            problems.append(f"ae_percentile must be in (0, 100] %, got {self.ae_percentile!r}")
        if not 0 < self.exposure_min <= self.exposure_max:
            problems.append(f"exposure limits must satisfy 0 < exposure_min <= exposure_max, got "
                            f"{self.exposure_min!r}, {self.exposure_max!r}")
        if not self.ae_max_step >= 1:
            problems.append(f"ae_max_step must be >= 1, got {self.ae_max_step!r}")
        if problems:
            raise ParameterError("Sensor: " + "; ".join(problems))

    @property
    def gain(self) -> float:
        """DN per unit relative radiance at the fixed ``exposure``."""
        return 255.0 * self.exposure


def metered_exposure(radiance: np.ndarray, window: np.ndarray, sensor: Sensor, previous: float | None) -> float:
    """Exposure of the next picture: the sensor's auto-exposure law.

    Parameters
    ----------
    radiance : (H, W) ndarray
        Relative radiance of the left camera's picture (before the Sun's glare:
        the metering window excludes it, as a flight camera's window on the
        tracked target does).
    window : (H, W) bool ndarray
        Metering window: the target's pixels.
    sensor : Sensor
        Auto-exposure settings.
    previous : float or None
        Exposure of the previous picture; None before the first.

    Returns
    -------
    float
        ``sensor.exposure`` without auto-exposure; else the exposure mapping
        the ``ae_percentile`` of the radiance in the window to
        ``ae_target_dn``, clipped to the limits and the rate limit. An empty
        window keeps the previous exposure.
    """
    if not sensor.auto_exposure:
        return float(sensor.exposure)
    start = float(sensor.exposure) if previous is None else float(previous)
    lit = radiance[window]
    if lit.size == 0:
        return start
    level = float(np.percentile(lit, sensor.ae_percentile))
    want = sensor.exposure_max if level <= 0 else sensor.ae_target_dn / (255.0 * level)
    want = min(max(want, sensor.exposure_min), sensor.exposure_max)
    if previous is not None:
        want = min(max(want, previous / sensor.ae_max_step), previous * sensor.ae_max_step)
    return float(want)


def sun_in_T(sun_C: np.ndarray, q_TC: np.ndarray) -> np.ndarray:
    """Unit sun direction in {T} from ``sun_C`` and ``q_TC``.

    Parameters
    ----------
    sun_C : (3,) ndarray
        Direction toward the Sun in {C} (any non-zero length).
    q_TC : (4,) ndarray
        Attitude of {T} relative to {C}, scalar-last.

    Returns
    -------
    (3,) ndarray
        ``D_TC sun_C``, normalised.
    """
    s = np.asarray(sun_C, dtype=float)
    n = np.linalg.norm(s)
    if not np.isfinite(n) or n < 1e-12:
        raise PortError(f"sun_C: not a direction: {s.tolist()}")
    return dcm(q_TC) @ (s / n)


def light_axes(sun_T: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rows ``a, b, s``: an orthonormal frame with ``s`` toward the sun."""
    s = np.asarray(sun_T, dtype=float) / np.linalg.norm(sun_T)
    helper = np.array([1.0, 0.0, 0.0]) if abs(s[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(helper, s)
    a /= np.linalg.norm(a)
    return np.array([a, np.cross(s, a), s])
