"""Can the chaser fly the synchronised hold? Thrust and torque it needs vs its limits.

Holding a point ``r`` fixed in {T} takes the inertial acceleration
``w_dot x r + w x (w x r)`` (Euler and centripetal terms; the point is at rest
in {T}), and keeping the chaser's attitude fixed in {T} takes the torque
``I_C w_dot + w x (I_C w)`` with ``w`` the target rate in {C}. Both are
checked before the run against a fraction of the thruster acceleration and
of the wheel torque (the rest is left to the feedback), along the target's
torque-free motion from its design rate (Euler's equations, RK4), and
during the run from the estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpo.blocks.controller.sliding_mode import cross

DEG = math.pi / 180.0


def omega_dot(omega_T: np.ndarray, I_T: np.ndarray, I_T_inv: np.ndarray) -> np.ndarray:
    """Torque-free Euler's equations ``I^-1 (-w x I w)`` [rad/s^2], in {T}.

    Parameters
    ----------
    omega_T : (3,) ndarray
        Target rate w.r.t. {I}, in {T} [rad/s].
    I_T, I_T_inv : (3, 3) ndarray
        Target inertia [kg m^2] and its inverse.

    Returns
    -------
    (3,) ndarray
    """
    return I_T_inv @ (-cross(omega_T, I_T @ omega_T))


def hold_acceleration(r_T: np.ndarray, omega_T: np.ndarray, omega_dot_T: np.ndarray) -> float:
    """``|w_dot x r + w x (w x r)|`` [m/s^2]: holding ``r_T`` fixed in {T}."""
    a = cross(omega_dot_T, r_T) + cross(omega_T, cross(omega_T, r_T))
    return math.sqrt(a @ a)


def hold_torque_bound(omega_T: np.ndarray, omega_dot_T: np.ndarray, I_C: np.ndarray) -> float:
    """Bound on ``|I_C w_dot + w x I_C w|`` [N m] for any chaser attitude.

    ``max(I) |w_dot| + (max(I) - min(I)) |w|^2``: the chaser's attitude in {T}
    is not known before the run, so its principal axes may lie anywhere.
    """
    w2 = omega_T @ omega_T
    return float(I_C.max() * math.sqrt(omega_dot_T @ omega_dot_T) + (I_C.max() - I_C.min()) * w2)


@dataclass(frozen=True)
class Feasibility:
    """Worst acceleration and torque of a synchronised hold, and the limits."""

    a_required: float
    a_available: float
    tau_required: float
    tau_available: float
    worst_r_T: tuple
    omega_max: float

    @property
    def ok(self) -> bool:
        """Both the acceleration and the torque fit."""
        return self.a_required <= self.a_available and self.tau_required <= self.tau_available

    @property
    def s_max(self) -> float:
        """Largest synchronisation fraction the thrusters allow (1 if feasible)."""
        if self.a_required <= self.a_available:
            return 1.0
        return self.a_available / self.a_required

    def message(self) -> str:
        """One line: required vs available acceleration and torque."""
        r = ", ".join(f"{v:.3g}" for v in self.worst_r_T)
        return (f"synchronised hold at r_T=[{r}] m with the target at up to {self.omega_max / DEG:.3g} deg/s "
                f"needs {1e3 * self.a_required:.3g} mm/s2 (available {1e3 * self.a_available:.3g} mm/s2) and "
                f"{1e3 * self.tau_required:.3g} mN m (available {1e3 * self.tau_available:.3g} mN m)")


def design_check(points_T: np.ndarray, omega0_T: np.ndarray, I_T: np.ndarray, horizon: float,
                 limits: tuple[float, float], I_C: np.ndarray) -> Feasibility:
    """Worst case of holding each point along the target's torque-free motion.

    Parameters
    ----------
    points_T : (n, 3) ndarray
        Hold points fixed in {T} [m].
    omega0_T : (3,) ndarray
        Target rate at the start [rad/s], in {T}.
    I_T : (3, 3) ndarray
        Target inertia [kg m^2].
    horizon : float
        How long the motion is followed [s]; sampled every 2 s (RK4 at
        ``|w| h <= 0.04 rad``: the rate error is far below the margin).
    limits : (float, float)
        Available acceleration [m/s^2] and torque [N m].
    I_C : (3,) ndarray
        Chaser principal moments [kg m^2].

    Returns
    -------
    Feasibility
    """
    I_inv = np.linalg.inv(I_T)
    f = lambda w: omega_dot(w, I_T, I_inv)  # noqa: E731 - the RK4 right-hand side
    w = np.asarray(omega0_T, dtype=float)
    h = 2.0
    a_req, tau_req, w_max, worst = 0.0, 0.0, 0.0, points_T[0]
    for _ in range(int(min(max(horizon, h), 20000.0) / h) + 1):
        wd = f(w)
        for r in points_T:
            a = hold_acceleration(r, w, wd)
            if a > a_req:
                a_req, worst = a, r
        tau_req = max(tau_req, hold_torque_bound(w, wd, I_C))
        w_max = max(w_max, math.sqrt(w @ w))
        k1 = wd
        k2 = f(w + 0.5 * h * k1)
        k3 = f(w + 0.5 * h * k2)
        k4 = f(w + h * k3)
        w = w + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return Feasibility(a_req, limits[0], tau_req, limits[1], tuple(np.asarray(worst).tolist()), w_max)
