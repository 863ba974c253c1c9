"""A coarse sun sensor: the worked example of docs/new-block.md.

The sensor looks along a fixed boresight in {C} with a conical field of
view. When the Sun is inside it, it reports the direction toward the Sun in
{C} with a small angular error; outside it reports zeros and ``sun_valid =
False``. The true direction comes from the dynamics block's ``sun_C``.

The maths is in pure functions (:func:`in_fov`, :func:`perturb`,
:func:`measure`); :class:`SunSensorBlock` only holds the parameters and the
noise generator. Everything the outside world sees is declared once, in
:data:`SPEC`.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from rpo.blocks.errors import ParameterError
from rpo.blocks.ports import Block, BlockSpec, Param, Port

SPEC = BlockSpec(
    name="sunsensor",
    doc="Coarse sun sensor: the Sun direction in {C} with angular noise and a field-of-view cut-off.",
    inputs=(
        Port("sun_C", "1", 3, "true unit vector from the chaser toward the Sun, in {C} (dynamics sun_C)"),
    ),
    outputs=(
        Port("sun_meas_C", "1", 3, "measured unit vector toward the Sun in {C}; zeros when the Sun is not seen"),
        Port("sun_valid", "1", 1, "the Sun is inside the field of view", default=False, kind="boolean"),
    ),
    params=(
        Param("boresight_C", "1", 3, [0.0, 1.0, 0.0], "sensor boresight in {C} (normalised)"),
        Param("fov_half_angle", "rad", 1, math.radians(60.0), "half-angle of the conical field of view",
              positive=True, upper=math.pi),
        Param("sigma", "rad", 1, 0.01, "angular noise: standard deviation per axis across the Sun line",
              lower=0.0),
        Param("seed", "1", 1, 0, "seed of the noise generator", kind="integer"),
    ),
)


def in_fov(sun_C: np.ndarray, boresight_C: np.ndarray, fov_half_angle: float) -> bool:
    """Whether the direction ``sun_C`` lies inside the field of view.

    Parameters
    ----------
    sun_C : (3,) ndarray
        Direction toward the Sun in {C} (any length; zero means no Sun).
    boresight_C : (3,) ndarray
        Unit boresight in {C}.
    fov_half_angle : float
        Half-angle of the cone [rad]; the edge counts as inside.

    Returns
    -------
    bool
    """
    norm = float(np.linalg.norm(sun_C))
    if norm == 0.0:
        # a master hands over zeros before the plant has published (or in eclipse): nothing seen
        return False
    return float(boresight_C @ sun_C) / norm >= math.cos(fov_half_angle)


def perturb(direction: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """A unit vector near ``direction``, tilted by Gaussian angular noise.

    Two independent errors of standard deviation ``sigma`` are added along
    two unit axes perpendicular to ``direction``, then the sum is
    normalised: the tilt angle is ``atan(sigma * |n|)`` with ``n`` a 2-D
    standard normal, ``~ sigma * |n|`` for the small ``sigma`` of a sensor.

    Parameters
    ----------
    direction : (3,) ndarray
        Unit vector.
    sigma : float
        Standard deviation per axis [rad].
    rng : numpy.random.Generator
        Source of the noise (seeded by the caller).

    Returns
    -------
    (3,) ndarray
        Unit vector.
    """
    # any vector not parallel to direction spans the perpendicular plane with it
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(direction, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(direction, e1)
    n1, n2 = rng.standard_normal(2)
    tilted = direction + sigma * (n1 * e1 + n2 * e2)
    return tilted / np.linalg.norm(tilted)


def measure(sun_C: np.ndarray, params: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """One sun-sensor reading of the true direction ``sun_C``.

    Parameters
    ----------
    sun_C : (3,) ndarray
        True direction toward the Sun in {C}.
    params : mapping
        Resolved parameters of :data:`SPEC` (``boresight_C`` normalised).
    rng : numpy.random.Generator
        Noise generator; not drawn from when the Sun is not seen.

    Returns
    -------
    dict
        ``sun_meas_C`` (unit vector, or zeros) and ``sun_valid``.
    """
    if not in_fov(sun_C, params["boresight_C"], params["fov_half_angle"]):
        return {"sun_meas_C": np.zeros(3), "sun_valid": False}
    direction = sun_C / np.linalg.norm(sun_C)
    if params["sigma"] > 0.0:
        direction = perturb(direction, params["sigma"], rng)
    return {"sun_meas_C": direction, "sun_valid": True}


class SunSensorBlock(Block):
    """Coarse sun sensor: reads the Sun direction held over each step.

    The output at ``t + dt`` is the reading of the input held over
    ``[t, t + dt]``. In a Gauss-Seidel system whose dynamics feeds the
    sensor, the dynamics steps first in each tick, so that input is the
    dynamics' ``sun_C`` at ``t + dt`` and the reading has no delay.
    """

    spec = SPEC

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        super().__init__(params)
        boresight = self.params["boresight_C"]
        norm = float(np.linalg.norm(boresight))
        if norm == 0.0:
            raise ParameterError(f"block {SPEC.name}: boresight_C must be non-zero, got {boresight.tolist()}")
        self.params["boresight_C"] = boresight / norm
        self.rng = np.random.default_rng(self.params["seed"])

    def initialize(self, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
        # a fresh stream: re-initialising replays the same noise
        self.rng = np.random.default_rng(self.params["seed"])
        return measure(u["sun_C"], self.params, self.rng)

    def step(self, t: float, dt: float, u: Mapping[str, Any]) -> dict[str, Any]:
        return measure(u["sun_C"], self.params, self.rng)
