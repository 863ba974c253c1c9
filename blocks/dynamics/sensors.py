"""Chaser gyro: true rate plus a constant bias plus white noise per sample."""

from __future__ import annotations

import numpy as np

_BATCH = 512  # samples drawn per call of the generator (one draw per step costs ~2 µs)


class Gyro:
    """Three-axis rate gyro in {C}.

    ``omega_gyro_C = omega_IC_C + bias_C + sigma * n``, ``n ~ N(0, I3)`` drawn
    afresh for every sample from a generator seeded once, so a run is
    reproducible from ``seed``. Samples are drawn in batches of 512; the
    sequence is the generator's stream in order, whatever the batch size.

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
        self._errors: list[list[float]] = []

    def measure(self, omega_IC_C: tuple[float, float, float]) -> tuple[float, float, float]:
        """One gyro sample in {C} [rad/s] of the true rate ``omega_IC_C`` [rad/s]."""
        if not self._errors:
            noise = self.sigma * self._rng.standard_normal((_BATCH, 3)) + self.bias_C
            self._errors = noise.tolist()[::-1]  # pop() from the end takes them in order
        e = self._errors.pop()
        return omega_IC_C[0] + e[0], omega_IC_C[1] + e[1], omega_IC_C[2] + e[2]
