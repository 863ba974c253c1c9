"""Guidance "hold a point fixed in {T}" for a rotating target, and the way into it.

A waypoint ``w`` of the guidance table can be held in two frames:

* synchronised, fixed in {T}: in {H} it sweeps a cone as the target turns,
  and the chaser needs the feed-forward acceleration of the rotating point;
* not synchronised, fixed in {R}, a frame frozen to {T} at the first usable
  estimate and inertially fixed after it (the target turns under the chaser).

The reference is the blend ``r = (1 - s) p + s w`` in {T}, ``p = D_TR w`` the
{R}-held point, with the synchronisation fraction ``s(t)`` rising 0 -> 1 over
``sync_t[0..1]`` and falling back over ``sync_t[2..3]`` along the same quintic
as the transfers (:func:`~rpo.blocks.controller.guidance.smoothstep5`):
velocity and acceleration of the reference stay continuous, so the
feed-forward has no steps. With ``s`` held at a plateau ``s_max < 1`` the
reference's inertial acceleration is exactly ``s_max`` times the
synchronised one (``(1 - s) p`` is inertially fixed), which is how an
infeasible hold is "flown as close as the limits allow".

Derivatives are taken in {T} (``v``, ``a``) as the position law expects;
``{T}`` turns at ``omega`` w.r.t. {R}, so a point fixed in {R} moves in {T}
at ``-omega x p``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpo.blocks.controller.guidance import smoothstep5
from rpo.blocks.controller.sliding_mode import cross
from rpo.blocks.errors import ParameterError


@dataclass(frozen=True)
class SyncSchedule:
    """Synchronisation fraction over time.

    Parameters
    ----------
    t : (4,) ndarray
        Start and end of the blend into synchronisation, start and end of the
        blend out of it [s]; ``t0 < t1 <= t2 < t3``.
    s_max : float
        Plateau of the fraction, in ``(0, 1]``.
    """

    t: np.ndarray
    s_max: float = 1.0

    @classmethod
    def from_params(cls, sync_t, s_max: float = 1.0) -> "SyncSchedule":
        """Checked schedule from the block's ``sync_t`` parameter.

        Raises
        ------
        ParameterError
            Times out of order, or ``s_max`` outside ``(0, 1]``.
        """
        t = np.asarray(sync_t, dtype=float).reshape(4)
        if not (t[0] < t[1] <= t[2] < t[3]):
            raise ParameterError(f"block controller: sync_t must satisfy t0 < t1 <= t2 < t3, got {t.tolist()}")
        if not 0.0 < s_max <= 1.0:
            raise ParameterError(f"block controller: synchronisation plateau must lie in (0, 1], got {s_max!r}")
        return cls(t=t, s_max=float(s_max))

    def fraction(self, time: float) -> tuple[float, float, float]:
        """``s``, ``ds/dt`` [1/s] and ``d2s/dt2`` [1/s^2] at ``time``."""
        t0, t1, t2, t3 = self.t
        if time < t2:
            d = t1 - t0
            s, ds, dds = smoothstep5((time - t0) / d)
            return self.s_max * s, self.s_max * ds / d, self.s_max * dds / d**2
        d = t3 - t2
        s, ds, dds = smoothstep5((time - t2) / d)
        return self.s_max * (1.0 - s), -self.s_max * ds / d, -self.s_max * dds / d**2


def rotate_frozen(D_TR: np.ndarray, omega_T: np.ndarray, dt: float) -> np.ndarray:
    """Advance ``D_TR`` by ``dt`` with {T} turning at ``omega_T`` w.r.t. {R}.

    Parameters
    ----------
    D_TR : (3, 3) ndarray
        Rotation {R} -> {T} now.
    omega_T : (3,) ndarray
        Rate of {T} w.r.t. {R} (= {I}), in {T} [rad/s], held over ``dt``.
    dt : float
        Interval [s].

    Returns
    -------
    (3, 3) ndarray
        ``exp(-[omega x] dt) D_TR`` (Rodrigues: exact for a constant rate,
        orthonormal to round-off, so no re-normalisation is needed).
    """
    phi = omega_T * dt
    a = math.sqrt(phi @ phi)
    if a < 1e-15:
        return D_TR
    k = phi / a
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = np.eye(3) - math.sin(a) * K + (1.0 - math.cos(a)) * (K @ K)
    return R @ D_TR


def blended_reference(w, s, D_TR, omega, omega_dot):
    """Reference position, velocity and acceleration in {T} for fraction ``s``.

    Parameters
    ----------
    w : tuple of three (3,) ndarray
        Waypoint-table position [m], velocity [m/s] and acceleration [m/s^2]
        at this time (the table's own frame: {T} when held synchronised).
    s : tuple of float
        ``s``, ``ds/dt``, ``d2s/dt2`` from :meth:`SyncSchedule.fraction`.
    D_TR : (3, 3) ndarray
        Rotation from the frozen frame {R} to {T}.
    omega, omega_dot : (3,) ndarray
        Target rate w.r.t. {I} in {T} [rad/s] and its rate [rad/s^2].

    Returns
    -------
    r, v, a : (3,) ndarray
        ``r = (1 - s) p + s w`` and its first two time derivatives taken in {T}.
    """
    r_w, v_w, a_w = w
    sv, ds, dds = s
    p = D_TR @ r_w
    pv_R = D_TR @ v_w
    p_dot = pv_R - cross(omega, p)
    p_ddot = D_TR @ a_w - 2.0 * cross(omega, pv_R) - cross(omega_dot, p) + cross(omega, cross(omega, p))
    d = r_w - p
    r = p + sv * d
    v = ds * d + (1.0 - sv) * p_dot + sv * v_w
    a = dds * d + 2.0 * ds * (v_w - p_dot) + (1.0 - sv) * p_ddot + sv * a_w
    return r, v, a


def inertial_acceleration(omega, omega_dot, r, v, a) -> np.ndarray:
    """Inertial acceleration of a reference point given in {T}, in {T} [m/s^2].

    ``a + 2 w x v + w x (w x r) + w_dot x r``: the relative, Coriolis,
    centripetal and Euler terms of the rotating target frame.

    Parameters
    ----------
    omega, omega_dot : (3,) ndarray
        Target rate [rad/s] and its rate [rad/s^2], in {T}.
    r, v, a : (3,) ndarray
        Position [m] and its derivatives in {T} [m/s, m/s^2], in {T}.

    Returns
    -------
    (3,) ndarray
        Acceleration of the point w.r.t. {I} (target centre of mass as
        origin), in {T}.
    """
    return a + 2.0 * cross(omega, v) + cross(omega, cross(omega, r)) + cross(omega_dot, r)
