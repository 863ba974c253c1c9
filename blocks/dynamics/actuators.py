"""Chaser actuators: six thrusters (per-axis force limit) and three reaction wheels.

The limits are applied once per integration sub-step, so the force and
torque are constant over each sub-step and the integrator never meets a
discontinuity inside one.
"""

from __future__ import annotations

Vec = tuple[float, float, float]


def saturate_force(F_C: Vec, F_max: Vec) -> Vec:
    """Thrust after the per-axis limit (a pair of opposed thrusters per axis).

    Parameters
    ----------
    F_C : tuple of 3 float
        Commanded force in {C} [N].
    F_max : tuple of 3 float
        Largest force magnitude per {C} axis [N].

    Returns
    -------
    tuple of 3 float
        Applied force in {C} [N], ``clip(F_C, -F_max, F_max)``.
    """
    return (min(max(F_C[0], -F_max[0]), F_max[0]), min(max(F_C[1], -F_max[1]), F_max[1]),
            min(max(F_C[2], -F_max[2]), F_max[2]))


def scale_force(F_C: Vec, scale: Vec) -> Vec:
    """Thrust delivered by thrusters with a per-axis scale factor error.

    Parameters
    ----------
    F_C : tuple of 3 float
        Force after the per-axis limit, in {C} [N].
    scale : tuple of 3 float
        Delivered over commanded thrust per {C} axis [1] (1: nominal).

    Returns
    -------
    tuple of 3 float
        Delivered force in {C} [N], ``scale * F_C`` element by element.
    """
    return (F_C[0] * scale[0], F_C[1] * scale[1], F_C[2] * scale[2])


def wheel_torque(T_C: Vec, h_C: Vec, T_max: Vec, h_max: Vec, dt: float) -> Vec:
    """Torque the wheels can apply to the body over ``dt``.

    Wheel ``i`` spins about body axis ``i``; it applies ``tau_i`` to the body
    and so gains ``-tau_i`` of momentum (``dh_i/dt = -tau_i``). The torque is
    first limited to ``T_max``; then, if holding it for ``dt`` would take the
    wheel past ``+-h_max``, it is reduced so the wheel reaches the limit
    exactly at the end of ``dt`` (and is zero once there): a wheel at its
    speed limit can only slow down.

    Parameters
    ----------
    T_C : tuple of 3 float
        Commanded torque on the chaser in {C} [N m].
    h_C : tuple of 3 float
        Wheel momenta along the {C} axes at the start of ``dt`` [N m s].
    T_max, h_max : tuple of 3 float
        Torque [N m] and momentum [N m s] limits per wheel.
    dt : float
        Duration the torque is held [s], ``> 0``.

    Returns
    -------
    tuple of 3 float
        Applied torque on the body in {C} [N m].
    """
    out = []
    for T, h, tm, hm in zip(T_C, h_C, T_max, h_max):
        tau = min(max(T, -tm), tm)
        h_end = h - tau * dt
        if h_end > hm:
            tau = (h - hm) / dt
        elif h_end < -hm:
            tau = (h + hm) / dt
        out.append(tau)
    return tuple(out)
