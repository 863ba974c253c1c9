"""Control design of the sliding-mode laws with python-control.

Linear models: the Clohessy-Wiltshire (CW) relative motion in {H} and the
chaser's small-angle rigid-body attitude, as :class:`control.StateSpace`.
Inside the boundary layer (``|S| << eps``) eqs. 6 and 10 are linear PD laws,

    F = -(alpha_p m / eps_p) (v_e + k_p r_e)
    T = -(alpha_a I / eps_a) (omega_e + k_a1 q_e,vec),  q_e,vec ~ phi / 2,

so the closed loop has the characteristic polynomials
``s^2 + c_p s + c_p k_p`` and ``s^2 + c_a s + c_a k_a1 / 2`` per axis
(``c = alpha / eps``, plus the small CW terms). The worked example places a
double pole at ``-p`` (critical damping, no overshoot into the target):
``c_p = 2p, k_p = p/2`` and ``c_a = 2p_a, k_a1 = p_a``. The reaching gain
``alpha`` comes from the actuator limit: ``alpha_p m`` and
``alpha_a max(I)`` are at most 85 % of the thruster force and wheel torque,
the rest is left for the feedforward and the other axes.

Every model has named signals (``x, y, z, vx, vy, vz`` and ``F_x`` ... for
CW; ``phi_x`` ..., ``omega_x`` ..., ``T_x`` ... for attitude);
:func:`position_loop` and :func:`attitude_loop` give each loop's ``L``,
``S = 1/(1+L)`` and ``T = L/(1+L)`` for Bode plots.

The nonlinear checks against the dynamics block are in ``design_sim.py``
(which imports this module, never the other way round); run
``python -m rpo.blocks.controller.design_example`` for the worked example.
See docs/control-design.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import brentq

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.errors import ParameterError

#: ``x`` with ``(1 + x) e^-x = 0.02``: 2 % settling of a double pole from rest, ``t_s = X_2PC / p``.
X_2PC = brentq(lambda x: (1.0 + x) * math.exp(-x) - 0.02, 1.0, 20.0)
#: Mean motion of the design's circular orbit [rad/s]: 500 km, the scenarios' ``altitude_m``.
N_DESIGN = mean_motion(R_E + 500e3)


#: Signal names of :func:`cw_model`: state = output ``[r_TC_H, v_TC_H]`` in {H}, input ``F_H``.
CW_STATES = ("x", "y", "z", "vx", "vy", "vz")
CW_INPUTS = ("F_x", "F_y", "F_z")
#: Signal names of :func:`attitude_model`: state = output ``[phi, omega]`` in {C}, input ``T_C``.
ATT_STATES = ("phi_x", "phi_y", "phi_z", "omega_x", "omega_y", "omega_z")
ATT_INPUTS = ("T_x", "T_y", "T_z")
AXES = ("x", "y", "z")


def cw_model(n: float, m: float) -> control.StateSpace:
    """CW relative motion: state ``[r_TC_H, v_TC_H]``, input ``F_H`` [N].

    Parameters
    ----------
    n : float
        Mean motion of the target's circular orbit [rad/s].
    m : float
        Chaser mass [kg].

    Returns
    -------
    control.StateSpace
        ``"cw"``: states and outputs ``x, y, z`` (``r_TC_H`` [m], X radial,
        Y along-track, Z orbit normal) and ``vx, vy, vz`` (its Hill-frame
        derivative [m/s]); inputs ``F_x, F_y, F_z`` (force in {H} [N]).

    References
    ----------
    Clohessy-Wiltshire: ``x'' = 3n^2 x + 2n y' + F_x/m``,
    ``y'' = -2n x' + F_y/m``, ``z'' = -n^2 z + F_z/m``; see docs/conventions.md.
    """
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3, 0], A[5, 2] = 3.0 * n * n, -n * n
    A[3, 4], A[4, 3] = 2.0 * n, -2.0 * n
    B = np.vstack([np.zeros((3, 3)), np.eye(3) / m])
    return control.ss(A, B, np.eye(6), np.zeros((6, 3)), name="cw", states=list(CW_STATES),
                      inputs=list(CW_INPUTS), outputs=list(CW_STATES))


def attitude_model(I_C) -> control.StateSpace:
    """Small-angle rigid body: state ``[phi, omega]`` in {C}, input ``T_C`` [N m].

    ``phi`` is the rotation vector of the chaser away from its reference
    [rad]; gyroscopic coupling is second order about rest and left out.

    Parameters
    ----------
    I_C : (3,) array_like
        Principal moments of inertia [kg m^2].

    Returns
    -------
    control.StateSpace
        ``"attitude"``: states and outputs ``phi_x, phi_y, phi_z`` [rad] and
        ``omega_x, omega_y, omega_z`` [rad/s]; inputs ``T_x, T_y, T_z`` [N m].
    """
    I_C = np.asarray(I_C, dtype=float)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    B = np.vstack([np.zeros((3, 3)), np.diag(1.0 / I_C)])
    return control.ss(A, B, np.eye(6), np.zeros((6, 3)), name="attitude", states=list(ATT_STATES),
                      inputs=list(ATT_INPUTS), outputs=list(ATT_STATES))


def position_gain(params: dict, n: float = 0.0) -> np.ndarray:
    """State feedback ``F = -K x`` of eq. 6 inside its boundary layer.

    With a target holding the Hill attitude (``omega_IT = n Z``) eq. 9's
    inertial velocity error is ``v_H + n Z x r_e``, hence the ``[n Z x]`` term.

    Returns
    -------
    (3, 6) ndarray
        ``K = (alpha_p m / eps_p) [k_p I + [n Z x], I]`` [N/m, N s/m].
    """
    c = params["alpha_p"] * params["m_C"] / params["eps_p"]
    wx = np.array([[0.0, -n, 0.0], [n, 0.0, 0.0], [0.0, 0.0, 0.0]])
    return c * np.hstack([params["k_p"] * np.eye(3) + wx, np.eye(3)])


def attitude_gain(params: dict) -> np.ndarray:
    """State feedback ``T = -K [phi, omega]`` of eq. 10 (``q_vec ~ phi/2``)."""
    c = params["alpha_a"] * np.asarray(params["I_C"], dtype=float) / params["eps_a"]
    return np.hstack([np.diag(c * params["k_a1"] / 2.0), np.diag(c)])


def closed_loop(plant: control.StateSpace, K: np.ndarray, name: str | None = None) -> control.StateSpace:
    """``x' = (A - B K) x + B u`` with full-state output, the plant's signal names.

    Parameters
    ----------
    plant : control.StateSpace
        :func:`cw_model` or :func:`attitude_model` (full-state output).
    K : (m, n) ndarray
        State feedback, ``u = -K x`` [input unit per state unit].
    name : str, optional
        Name of the result (default ``"<plant>_cl"``).

    Returns
    -------
    control.StateSpace
        Inputs: a signal added to the plant input (same names); states and
        outputs: the plant's.
    """
    gain = control.ss(np.zeros((0, 0)), np.zeros((0, plant.noutputs)), np.zeros((plant.ninputs, 0)), K,
                      inputs=plant.output_labels, outputs=plant.input_labels, name="K")
    return control.feedback(plant, gain, name=name or f"{plant.name}_cl", inputs=plant.input_labels,
                            outputs=plant.output_labels, states=plant.state_labels)


@dataclass(frozen=True)
class LoopTransfers:
    """One loop broken at a plant input: ``L``, ``S = 1/(1+L)``, ``T = L/(1+L)``.

    All three are SISO :class:`control.StateSpace` with named signals, for
    ``control.bode_plot``, ``control.margin`` and friends. For input ``u``
    (e.g. ``F_z``): ``L`` maps ``u`` to the feedback ``u_fb = K_u x``;
    ``S`` maps an input disturbance ``d_u`` to ``u``; ``T`` maps ``d_u`` to
    ``u_fb``. They stay state-space on purpose: the double poles at ``-p``
    are ill-conditioned roots of a polynomial, so a transfer-function
    ``minreal`` moves them by ~1e-3 1/s and cancels the wrong factors.
    """

    L: control.StateSpace
    S: control.StateSpace
    T: control.StateSpace


def loop_transfers(plant: control.StateSpace, K: np.ndarray, channel: int, tag: str = "") -> LoopTransfers:
    """``L``, ``S`` and ``T`` at input ``channel``, the other channels closed.

    Parameters
    ----------
    plant : control.StateSpace
        Full-state-output plant with named inputs.
    K : (m, n) ndarray
        State feedback ``u = -K x``.
    channel : int
        Plant input where the loop is broken (0-based).
    tag : str
        Middle part of the names, e.g. ``"pos"`` gives ``L_pos_z``.

    Returns
    -------
    LoopTransfers
        The poles of ``S`` and ``T`` are those of :func:`closed_loop`: ``A - B K``.
    """
    if not 0 <= channel < K.shape[0]:
        raise ParameterError(f"channel={channel!r}: the plant has inputs 0..{K.shape[0] - 1}")
    u = plant.input_labels[channel]
    suffix = f"{tag}_{u.split('_')[-1]}" if tag else u
    others = [j for j in range(K.shape[0]) if j != channel]
    A_j = plant.A - plant.B[:, others] @ K[others]
    L = control.ss(A_j, plant.B[:, [channel]], K[[channel]], 0.0, inputs=[u], outputs=[f"{u}_fb"],
                   name=f"L_{suffix}")
    # negative feedback (python-control's default sign): S = 1/(1+L), T = L/(1+L)
    S = control.feedback(1, L, name=f"S_{suffix}", inputs=[f"d_{u}"], outputs=[u])
    T = control.feedback(L, 1, name=f"T_{suffix}", inputs=[f"d_{u}"], outputs=[f"{u}_fb"])
    return LoopTransfers(L, S, T)


def _axis_index(axis: str) -> int:
    if axis not in AXES:
        raise ParameterError(f"axis={axis!r}: expected one of {', '.join(AXES)}")
    return AXES.index(axis)


def position_loop(params: dict, n: float = N_DESIGN, axis: str = "z") -> LoopTransfers:
    """Loop, sensitivity and complementary sensitivity of eq. 6 on one {H} axis.

    Parameters
    ----------
    params : dict
        ControllerBlock parameters (``m_C``, ``k_p``, ``alpha_p``, ``eps_p``).
    n : float
        Mean motion [rad/s].
    axis : {"x", "y", "z"}
        Force input where the loop is broken (radial, along-track, normal).

    Returns
    -------
    LoopTransfers
        ``L_pos_<axis>``, ``S_pos_<axis>``, ``T_pos_<axis>`` (force in [N]).
    """
    return loop_transfers(cw_model(n, params["m_C"]), position_gain(params, n), _axis_index(axis), "pos")


def attitude_loop(params: dict, axis: str = "x") -> LoopTransfers:
    """Loop, sensitivity and complementary sensitivity of eq. 10 on one {C} axis.

    Parameters
    ----------
    params : dict
        ControllerBlock parameters (``I_C``, ``k_a1``, ``alpha_a``, ``eps_a``).
    axis : {"x", "y", "z"}
        Torque input where the loop is broken.

    Returns
    -------
    LoopTransfers
        ``L_att_<axis>``, ``S_att_<axis>``, ``T_att_<axis>`` (torque in [N m]).
    """
    return loop_transfers(attitude_model(params["I_C"]), attitude_gain(params), _axis_index(axis), "att")


def loop_margins(plant: control.StateSpace, K: np.ndarray, channel: int) -> tuple[float, float, float]:
    """Gain margin, phase margin [deg] and crossover [rad/s] at one input.

    The loop is broken at input ``channel`` with the other channels closed
    (``L`` of :func:`loop_transfers`).
    """
    gm, pm, _, wc = control.margin(loop_transfers(plant, K, channel).L)
    return float(gm), float(pm), float(wc)


def settling_time(t: np.ndarray, err: np.ndarray, band: float = 0.02) -> float:
    """Last time ``|err|`` is outside ``band * |err(0)|`` [s]."""
    outside = np.flatnonzero(np.abs(err) > band * abs(err[0]))
    return float(t[min(outside[-1] + 1, len(t) - 1)]) if outside.size else float(t[0])


def predicted_settling(sys_cl: control.StateSpace, x0, axis: int, t_end: float, dt: float = 0.1) -> float:
    """2 % settling time of state ``axis`` of the linear loop from ``x0`` [s]."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    resp = control.initial_response(sys_cl, T=t, X0=np.asarray(x0, dtype=float))
    return settling_time(resp.time, resp.outputs[axis])


def _round_sig(x: float, digits: int) -> float:
    return float(f"{x:.{digits}g}")


def _pole_for(settling: float) -> float:
    """Double-pole magnitude for a 2 % settling time, rounded *up* to one digit."""
    p = X_2PC / settling
    scale = 10.0 ** math.floor(math.log10(p))
    return round(math.ceil(p / scale - 1e-9) * scale, 12)


def design_position_gains(settling_s: float, F_max: float, m: float, share: float = 0.85) -> dict:
    """``k_p, alpha_p, eps_p`` for a settling time and a thruster limit.

    Parameters
    ----------
    settling_s : float
        Required 2 % settling time of a small position error [s].
    F_max : float
        Thruster force per axis [N].
    m : float
        Chaser mass [kg].
    share : float
        Share of ``F_max`` given to the sliding-mode term, the rest is left
        for the feedforward.

    Returns
    -------
    dict
        ``{"k_p", "alpha_p", "eps_p"}``: double pole at ``-p`` (``p`` rounded
        up to one digit, so the settling time is met), ``alpha_p`` the force
        share over the mass (two digits), ``eps_p = alpha_p / (2 p)``.
    """
    p = _pole_for(settling_s)
    alpha = _round_sig(share * F_max / m, 2)
    return {"k_p": p / 2.0, "alpha_p": alpha, "eps_p": _round_sig(alpha / (2.0 * p), 4)}


def design_attitude_gains(settling_s: float, T_max: float, I_C, share: float = 0.85) -> dict:
    """``k_a1, k_a2, alpha_a, eps_a`` for a settling time and a wheel torque.

    Same rule as :func:`design_position_gains` with ``q_vec ~ phi/2``:
    ``k_a1 = k_a2 = p``, ``eps_a = alpha_a / (2 p)``, ``alpha_a max(I) =
    share * T_max``.
    """
    p = _pole_for(settling_s)
    alpha = _round_sig(share * T_max / float(np.max(I_C)), 2)
    return {"k_a1": p, "k_a2": p, "alpha_a": alpha, "eps_a": _round_sig(alpha / (2.0 * p), 4)}


def worked_example(settling_pos_s: float = 60.0, settling_att_s: float = 20.0, F_max: float = 0.05,
                   T_max: float = 5e-3, m: float = 3.59, I_C=(0.040, 0.035, 0.045)) -> dict:
    """The scenario's controller parameters from its requirements.

    Requirements: a small position error settles (2 %) within 60 s, a small
    pointing error within 20 s, with 50 mN thrusters, 5 mN m wheels, the
    3.59 kg chaser. Returns a dict of ControllerBlock parameters.
    """
    params = {"m_C": m, "I_C": list(I_C), "thr_F_max": F_max, "T_max": [T_max] * 3}
    params.update(design_position_gains(settling_pos_s, F_max, m))
    params.update(design_attitude_gains(settling_att_s, T_max, I_C))
    return params


def analyse(params: dict, n: float, dt: float = 0.1) -> dict:
    """Poles (continuous and ZOH-discrete at ``dt``), margins, settling times."""
    pos_ol, att_ol = cw_model(n, params["m_C"]), attitude_model(params["I_C"])
    Kp, Ka = position_gain(params, n), attitude_gain(params)
    pos_cl, att_cl = closed_loop(pos_ol, Kp), closed_loop(att_ol, Ka)
    pos_d = control.c2d(pos_ol, dt, "zoh")
    return {
        "pos_poles": np.sort_complex(pos_cl.poles()),
        "att_poles": np.sort_complex(att_cl.poles()),
        "pos_poles_discrete_as_s": np.sort_complex(np.log(np.linalg.eigvals(pos_d.A - pos_d.B @ Kp)) / dt),
        "pos_margins": [loop_margins(pos_ol, Kp, j) for j in range(3)],
        "att_margins": [loop_margins(att_ol, Ka, j) for j in range(3)],
        "pos_settling_s": predicted_settling(pos_cl, [0, 0, 0.5, 0, 0, 0], 2, 300.0),
        "att_settling_s": predicted_settling(att_cl, [0.02, 0, 0, 0, 0, 0], 0, 100.0),
        "pos_cl": pos_cl,
        "att_cl": att_cl,
    }
