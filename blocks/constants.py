"""Physical constants of the Earth, defined once for every block.

Values: WGS-84 / EGM-96, the set the dynamics, the estimator's process model,
the control design and the scenario library all share, so a change here moves
all of them together.
"""

from __future__ import annotations

import math

from rpo.blocks.errors import ParameterError

MU = 3.986004418e14
"""Earth's gravitational parameter [m^3/s^2] (WGS-84 / EGM-96)."""
R_E = 6378137.0
"""Earth's equatorial radius [m] (WGS-84)."""
J2 = 1.08262668e-3
"""Earth's second zonal harmonic [1] (EGM-96)."""


def mean_motion(a: float) -> float:
    """Mean motion ``n = sqrt(MU / a^3)`` of an orbit about the Earth.

    Parameters
    ----------
    a : float
        Semi-major axis [m] (``R_E + altitude`` for a circular orbit), > 0.

    Returns
    -------
    float
        Mean motion [rad/s].

    Raises
    ------
    ParameterError
        ``a`` is not a positive finite number.
    """
    if not (math.isfinite(a) and a > 0.0):
        raise ParameterError(f"mean_motion: semi-major axis must be > 0 m, got {a!r}")
    return math.sqrt(MU / a ** 3)
