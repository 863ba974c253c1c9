"""Light and sensor settings: collimated sun, weak Earth albedo, exposure, noise.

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
    """

    earth_albedo: float = 0.04
    shadow_map: int = 1024
    shadow_bias: float = 0.04

    def __post_init__(self) -> None:
        if not self.earth_albedo >= 0:
            raise ParameterError(f"Lighting: earth_albedo must be >= 0, got {self.earth_albedo!r}")
        if self.shadow_map < 16:
            raise ParameterError(f"Lighting: shadow_map must be >= 16 texels, got {self.shadow_map!r}")


@dataclass(frozen=True)
class Sensor:
    """Camera electronics: ``DN = 255 * exposure * radiance + N(0, read_noise)``.

    Parameters
    ----------
    exposure : float
        Relative exposure (1: a white face lit head-on reaches 255 DN), > 0.
    read_noise : float
        Read noise standard deviation [DN], >= 0.
    seed : int
        Noise seed; frame ``k`` of camera ``c`` uses the stream (seed, k, c).
    """

    exposure: float = 0.9
    read_noise: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        problems = []
        if not self.exposure > 0:
            problems.append(f"exposure must be > 0, got {self.exposure!r}")
        if not self.read_noise >= 0:
            problems.append(f"read_noise must be >= 0 DN, got {self.read_noise!r}")
        if problems:
            raise ParameterError("Sensor: " + "; ".join(problems))

    @property
    def gain(self) -> float:
        """DN per unit relative radiance."""
        return 255.0 * self.exposure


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
