"""The full 29-element state of target and chaser and its RK4 propagation.

State layout (all in float64, {I} = inertial)::

    0:3   r_T_I       target position [m]
    3:6   v_T_I       target velocity [m/s]
    6:9   dr_I        r_C - r_T, chaser relative to target [m]
    9:12  dv_I        v_C - v_T [m/s]
    12:16 q_TI        target attitude (scalar-last)
    16:19 omega_IT_T  target rate [rad/s]
    19:23 q_CI        chaser attitude
    23:26 omega_IC_C  chaser rate [rad/s]
    26:29 h_wheels_C  wheel momenta along the {C} axes [N m s]

The chaser is carried *relative* to the target (Encke-like), with the
differential gravity computed without cancellation, so an 18 m separation is
resolved to the integrator's accuracy instead of to ``eps * 7e6 m``.

Why a hand-written fixed-step RK4 and not ``scipy.integrate.solve_ivp``: the
master steps this block every 0.1 s with new inputs, so the integrator
restarts each step; one ``solve_ivp`` call per step costs 250-430 µs (RK45 or
DOP853 at rtol 1e-10: set-up, step-size selection, numpy overhead; measured in
``bench/bench_dynamics_direct.py``), 5-9x this whole block step. One RK4 step
of 0.1 s on this smooth problem (orbit period ~5700 s, body rates <~0.15 rad/s)
is accurate to ~2.5e-6 m on the relative position over a whole orbit
(measured against DOP853, see ``docs/blocks/dynamics.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rpo.blocks.dynamics.attitude import euler_rates
from rpo.blocks.dynamics.orbit import gravity_pair
from rpo.blocks.rotation_kernels import dcm_rows, mat_t_vec, quat_rate

State = tuple[float, ...]
Vec = tuple[float, float, float]
N_STATE = 29
ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Model:
    """Constants of the right-hand side.

    Attributes
    ----------
    j2_on : bool
        Include Earth's J2.
    inv_mass_C : float
        1 / chaser mass [1/kg].
    I_T, I_T_inv, I_C, I_C_inv : tuple of 9 float
        Target and chaser inertia in body axes [kg m^2] and inverses, row-major.
    """

    j2_on: bool
    inv_mass_C: float
    I_T: tuple
    I_T_inv: tuple
    I_C: tuple
    I_C_inv: tuple


def derivative(x: State, m: Model, F_C: Vec, tau_C: Vec) -> State:
    """Time derivative of the state.

    Parameters
    ----------
    x : sequence of 29 float
        State (layout in the module docstring).
    m : Model
        Constants.
    F_C : tuple of 3 float
        Applied thrust on the chaser in {C} [N] (already saturated).
    tau_C : tuple of 3 float
        Applied wheel torque on the chaser body in {C} [N m] (already limited).

    Returns
    -------
    tuple of 29 float
        ``dx/dt``.
    """
    ax, ay, az, gx, gy, gz = gravity_pair(x[0], x[1], x[2], x[6], x[7], x[8], m.j2_on)
    q_CI = (x[19], x[20], x[21], x[22])
    # thrust: {C} -> {I} with D_IC = D_CI^T at this stage's attitude
    fx, fy, fz = mat_t_vec(dcm_rows(q_CI), F_C)
    k = m.inv_mass_C
    w_T = (x[16], x[17], x[18])
    w_C = (x[23], x[24], x[25])
    h_C = (x[26], x[27], x[28])
    return (x[3], x[4], x[5], ax, ay, az,
            x[9], x[10], x[11], gx + k * fx, gy + k * fy, gz + k * fz,
            *quat_rate((x[12], x[13], x[14], x[15]), w_T),
            *euler_rates(w_T, m.I_T, m.I_T_inv, ZERO3, ZERO3),
            *quat_rate(q_CI, w_C),
            *euler_rates(w_C, m.I_C, m.I_C_inv, tau_C, h_C),
            -tau_C[0], -tau_C[1], -tau_C[2])


def rk4_step(x: State, h: float, m: Model, F_C: Vec, tau_C: Vec) -> State:
    """One classical Runge-Kutta step of length ``h`` [s], inputs held.

    The quaternions are renormalised afterwards (RK4 drifts off the unit
    sphere by ~(omega h)^5 per step).
    """
    # stages as lists: derivative() only indexes them, and tuple() would cost a copy each
    k1 = derivative(x, m, F_C, tau_C)
    hh = 0.5 * h
    k2 = derivative([a + hh * b for a, b in zip(x, k1)], m, F_C, tau_C)
    k3 = derivative([a + hh * b for a, b in zip(x, k2)], m, F_C, tau_C)
    k4 = derivative([a + h * b for a, b in zip(x, k3)], m, F_C, tau_C)
    h6 = h / 6.0
    y = [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
    for i in (12, 19):
        n = math.sqrt(y[i] * y[i] + y[i + 1] * y[i + 1] + y[i + 2] * y[i + 2] + y[i + 3] * y[i + 3])
        y[i], y[i + 1], y[i + 2], y[i + 3] = y[i] / n, y[i + 1] / n, y[i + 2] / n, y[i + 3] / n
    return tuple(y)
