"""The position loop linearised about a reference rotating with the target (issue 14).

A chaser synchronised with a target spinning at a steady ``w`` (the
nutation's slow ``w_dot`` and the orbit's ``n`` left out: ``n`` is 16x below
1 deg/s) sees, in {T} coordinates, its deviation ``x`` from the hold point
obey

    x'' = -2 w x x' - w x (w x x) + F / m

(Coriolis and centripetal terms; the reference's own acceleration is
cancelled by the feed-forward). Eq. 6 inside its boundary layer with eq. 9's
inertial velocity error ``v_e = x' + w x x`` is the state feedback

    F = -c m [(k_p I + [w x]) x + x'],   c = alpha_p / eps_p.

Written in inertial coordinates this is the non-rotating loop, so the
closed-loop poles only shift by ``+-j|w|`` in {T}; what the spin changes is
each thruster channel's loop with the other two closed (the Coriolis
coupling), i.e. the single-axis gain, phase and delay margins at the
thrusters fixed in {C} = {T}. :func:`margins_vs_spin` tabulates them, and
the same for a law that leaves out the ``[w x] x`` term (a rotating-frame PD
on the {T} coordinates), which loses stability once ``|w|^2 > c k_p``.
"""

from __future__ import annotations

import control
import numpy as np

from rpo.blocks.controller.design import CW_INPUTS, CW_STATES, loop_transfers


def skew(w: np.ndarray) -> np.ndarray:
    """``[w x]`` as a 3x3 matrix."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotating_model(omega_T, m: float) -> control.StateSpace:
    """Deviation from a hold point fixed in {T}, in {T} coordinates.

    Parameters
    ----------
    omega_T : (3,) array_like
        Steady target rate in {T} [rad/s].
    m : float
        Chaser mass [kg].

    Returns
    -------
    control.StateSpace
        ``rot``: states = outputs ``x, y, z`` [m] and ``vx, vy, vz`` [m/s]
        (deviation in {T} and its {T}-frame derivative), inputs ``F_x, F_y,
        F_z`` (force in {T} [N]).
    """
    W = skew(np.asarray(omega_T, dtype=float))
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-W @ W, -2.0 * W]])
    B = np.vstack([np.zeros((3, 3)), np.eye(3) / m])
    return control.ss(A, B, np.eye(6), np.zeros((6, 3)), name="rot", states=list(CW_STATES),
                      inputs=list(CW_INPUTS), outputs=list(CW_STATES))


def sync_gain(params: dict, omega_T, inertial_velocity: bool = True) -> np.ndarray:
    """State feedback ``F = -K x`` of eq. 6 about the rotating reference.

    Parameters
    ----------
    params : dict
        ControllerBlock parameters (``m_C``, ``k_p``, ``alpha_p``, ``eps_p``).
    omega_T : (3,) array_like
        Steady target rate in {T} [rad/s].
    inertial_velocity : bool
        ``True``: eq. 9's inertial velocity error (the block's law);
        ``False``: the {T}-frame derivative instead (for comparison).

    Returns
    -------
    (3, 6) ndarray
        ``c m [k_p I + [w x], I]`` [N/m, N s/m] (without ``[w x]`` when
        ``inertial_velocity`` is false).
    """
    c = params["alpha_p"] * params["m_C"] / params["eps_p"]
    W = skew(np.asarray(omega_T, dtype=float)) if inertial_velocity else np.zeros((3, 3))
    return c * np.hstack([params["k_p"] * np.eye(3) + W, np.eye(3)])


def margins_vs_spin(params: dict, rates, axis_T=(0.0, 1.0, 0.0), channel: int = 0,
                    inertial_velocity: bool = True) -> list[dict]:
    """Closed-loop stability and single-channel margins at each spin rate.

    Parameters
    ----------
    params : dict
        ControllerBlock parameters.
    rates : sequence of float
        Spin rates [rad/s] about ``axis_T``.
    axis_T : (3,) array_like
        Spin axis in {T} (normalised here).
    channel : int
        Thruster axis of {C} = {T} where the loop is broken (0, 1, 2).
    inertial_velocity : bool
        As for :func:`sync_gain`.

    Returns
    -------
    list of dict
        Per rate: ``rate`` [rad/s], ``max_real_pole`` [1/s] of ``A - B K``,
        ``gain_margin`` (inf when unbounded), ``phase_margin`` [deg],
        ``crossover`` [rad/s] and ``delay_margin`` [s] (phase margin /
        crossover).
    """
    a = np.asarray(axis_T, dtype=float)
    a = a / np.linalg.norm(a)
    rows = []
    for rate in rates:
        w = rate * a
        plant = rotating_model(w, params["m_C"])
        K = sync_gain(params, w, inertial_velocity)
        poles = np.linalg.eigvals(plant.A - plant.B @ K)
        gm, pm, _, wc = control.margin(loop_transfers(plant, K, channel).L)
        rows.append({"rate": float(rate), "max_real_pole": float(poles.real.max()), "gain_margin": float(gm),
                     "phase_margin": float(pm), "crossover": float(wc),
                     "delay_margin": float(np.radians(pm) / wc) if wc > 0 else float("inf")})
    return rows
