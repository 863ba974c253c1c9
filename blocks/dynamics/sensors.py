"""Chaser gyro: true rate plus a constant bias plus white noise per sample."""

from __future__ import annotations

import numpy as np


class Gyro:
    """Three-axis rate gyro in {C}.

    ``omega_gyro_C = omega_IC_C + bias_C + sigma * n``, ``n ~ N(0, I3)`` drawn
    afresh for every sample from a generator seeded once, so a run is
    reproducible from ``seed``.

    Parameters
    ----------
    bias_C : (3,) ndarray
        Constant bias in {C} [rad/s].
    sigma : float
        Standard deviation of the white noise per sample and axis [rad/s].
    seed : int
        Seed of the noise generator.
    """

    def __init__(self, bias_C: np.ndarray, sigma: float, seed: int) -> None:
        self.bias_C = np.asarray(bias_C, dtype=float).copy()
        self.sigma = float(sigma)
        self._rng = np.random.default_rng(seed)

    def measure(self, omega_IC_C: tuple[float, float, float]) -> np.ndarray:
        """One gyro sample in {C} [rad/s] of the true rate ``omega_IC_C`` [rad/s]."""
        return np.array(omega_IC_C) + self.bias_C + self.sigma * self._rng.standard_normal(3)
