"""Waypoint guidance: the manoeuvre time table as a smooth reference.

The table (paper Table 1 / Fig. 10) is a list of waypoints ``(t_k, p_k)``:
the reference is at ``p_k`` at time ``t_k`` and moves from ``p_k`` to
``p_{k+1}`` along a straight line in {T} with the quintic smoothstep
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``, ``tau = (t - t_k)/(t_{k+1} - t_k)``.
A hold is two consecutive waypoints at the same place. Before ``t_0`` and
after the last time the reference stays at the end points.

Why quintic: velocity *and* acceleration are continuous (zero at both ends),
so the velocity and acceleration feedforward of the position law have no
jumps and the thrusters see no step commands when a transfer starts. A cosine
blend has continuous velocity but an acceleration step at both ends.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from rpo.blocks.errors import ParameterError


def smoothstep5(tau: float) -> tuple[float, float, float]:
    """Quintic blend and its first two derivatives with respect to ``tau``.

    Parameters
    ----------
    tau : float
        Normalised time in the segment, clipped to ``[0, 1]``.

    Returns
    -------
    s, ds, dds : float
        ``s(tau)``, ``s'(tau)``, ``s''(tau)`` (dimensionless).
    """
    t = min(max(tau, 0.0), 1.0)
    s = t**3 * (10.0 - 15.0 * t + 6.0 * t * t)
    ds = 30.0 * t * t * (1.0 - t) ** 2
    dds = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
    return s, ds, dds


@dataclass(frozen=True)
class WaypointTable:
    """A time table of reference positions in {T}.

    Parameters
    ----------
    t : (n,) ndarray
        Waypoint times [s], strictly increasing.
    r_T : (n, 3) ndarray
        Reference chaser positions relative to the target, in {T} [m].
    """

    t: np.ndarray
    r_T: np.ndarray
    # per segment, computed once (the reference runs every control step): the times as
    # floats for bisect, each segment's displacement r[k+1] - r[k] (the same bits)
    _t: list = field(init=False, repr=False, compare=False)
    _delta: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_t", [float(x) for x in self.t])
        object.__setattr__(self, "_delta", np.diff(self.r_T, axis=0) if len(self.t) > 1 else np.zeros((0, 3)))

    @classmethod
    def from_params(cls, wp_n: int, wp_t: np.ndarray, wp_r_T: np.ndarray) -> "WaypointTable":
        """Build the table from the block's flat parameter arrays.

        Raises
        ------
        ParameterError
            If the first ``wp_n`` times are not strictly increasing.
        """
        t = np.asarray(wp_t, dtype=float)[:wp_n]
        r = np.asarray(wp_r_T, dtype=float).reshape(-1, 3)[:wp_n]
        if np.any(np.diff(t) <= 0.0):
            raise ParameterError(f"block controller: wp_t must be strictly increasing, got {t.tolist()}")
        return cls(t=t, r_T=r)

    def reference(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration at ``time``.

        Parameters
        ----------
        time : float
            Simulation time [s].

        Returns
        -------
        r_req_T, v_req_T, a_req_T : (3,) ndarray
            Position [m] and its first and second time derivatives taken in
            {T} [m/s, m/s^2], all in {T}.
        """
        k, moving, s, v_scale, a_scale = self.segment(time)
        if not moving:
            return self.r_T[k].copy(), np.zeros(3), np.zeros(3)
        delta = self._delta[k]
        return self.r_T[k] + s * delta, v_scale * delta, a_scale * delta

    def segment(self, time: float) -> tuple[int, bool, float, float, float]:
        """Where ``time`` falls in the table, as :meth:`reference` and the compiled step use it.

        Parameters
        ----------
        time : float
            Simulation time [s].

        Returns
        -------
        k : int
            Waypoint index: the segment from waypoint ``k``, or the end point held.
        moving : bool
            False at an end point: the reference is ``r_T[k]`` at rest.
        s, v_scale, a_scale : float
            The reference is ``r_T[k] + s d``, velocity ``v_scale d``, acceleration
            ``a_scale d``, with ``d = r_T[k + 1] - r_T[k]`` [1, 1/s, 1/s^2].
        """
        t = self._t
        if time <= t[0] or len(t) == 1:
            return 0, False, 0.0, 0.0, 0.0
        if time >= t[-1]:
            return len(t) - 1, False, 0.0, 0.0, 0.0
        k = bisect_right(t, time) - 1
        duration = t[k + 1] - t[k]
        s, ds, dds = smoothstep5((time - t[k]) / duration)
        return k, True, s, ds / duration, dds / duration**2

    def rows(self) -> np.ndarray:
        """``(n, 6)`` rows ``r_T[k], d_k`` (``d`` of the last row 0), for the compiled step."""
        delta = np.zeros((len(self.t), 3))
        delta[:len(self._delta)] = self._delta
        return np.ascontiguousarray(np.hstack((self.r_T, delta)))
