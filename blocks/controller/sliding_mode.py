"""Sliding-mode position and attitude laws (Terui eqs. 6-16), as pure functions.

Frames and names follow docs/conventions.md. The paper's ``r^C_C`` (chaser
relative to the target, in {C}) is ``-r_CT_C``; ``D^C_T = dcm(q_TC).T``.
The forms implemented here, and why where the paper's text is garbled, are
written out in docs/blocks/controller.md.

All vectors are ``(3,)`` float arrays; nothing here allocates more than a few
small arrays, because the controller runs 10^4 times per manoeuvre.
"""

from __future__ import annotations

import math

import numpy as np

_E2 = np.array([0.0, 1.0, 0.0])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors.

    Written out because ``np.cross`` costs ~10 us per call on 3-vectors
    (argument broadcasting), a large share of one controller step.
    """
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def sgn(x: float) -> float:
    """Sign with ``sgn(0) = +1``, so eq. 11's terms never vanish at w = 0."""
    return 1.0 if x >= 0.0 else -1.0


def reaching_law(S: np.ndarray, alpha: float, scale, eps: float) -> np.ndarray:
    """Boundary-layer sliding-mode law ``-alpha * scale * S / (|S| + eps)``.

    Parameters
    ----------
    S : (3,) ndarray
        Sliding surface value.
    alpha : float
        Reaching gain (eq. 6: [m/s^2]; eq. 10: [rad/s^2]).
    scale : float or (3,) ndarray
        Chaser mass [kg] (eq. 6) or principal inertia [kg m^2] (eq. 10).
    eps : float
        Boundary layer, same unit as ``S``; ``eps > 0`` prevents chattering.

    Returns
    -------
    (3,) ndarray
        Force [N] or torque [N m]. Each element is bounded by
        ``alpha * scale``; inside ``|S| << eps`` it is the linear law
        ``-(alpha scale / eps) S``.

    References
    ----------
    Terui, eqs. (6) and (10).
    """
    return -alpha * np.asarray(scale) * S / (math.sqrt(S @ S) + eps)


def position_errors(r_CT_C, v_TC_C, D_CT, omega_IT_T, r_req_T, v_req_T=None):
    """Position and velocity error of the chaser w.r.t. its reference point.

    Parameters
    ----------
    r_CT_C : (3,) ndarray
        Chaser->target position in {C} [m] (the paper's ``r^C_C`` is its negative).
    v_TC_C : (3,) ndarray
        Inertial time derivative of ``r_C - r_T``, in {C} [m/s] (paper ``v^C_C``).
    D_CT : (3, 3) ndarray
        Rotation {T} -> {C} (paper ``D^C_T``).
    omega_IT_T : (3,) ndarray
        Target angular velocity w.r.t. {I}, in {T} [rad/s].
    r_req_T : (3,) ndarray
        Reference chaser position relative to the target, in {T} [m].
    v_req_T : (3,) ndarray or None
        Time derivative of ``r_req_T`` taken in {T} [m/s]; ``None`` for the
        paper's eq. 9, which treats the reference as fixed in {T}.

    Returns
    -------
    r_e_C, v_e_C : (3,) ndarray
        Eq. 8 ``r_C - D_CT r_req`` [m] and eq. 9
        ``v_C - D_CT (omega_IT x r_req + v_req)`` [m/s], in {C}. ``v_e_C`` is
        the inertial derivative of the error vector, because the reference's
        inertial velocity is ``omega_IT x r_req + d r_req/dt|_T``.

    References
    ----------
    Terui, eqs. (8) and (9).
    """
    r_e_C = -r_CT_C - D_CT @ r_req_T
    v_ref_T = cross(omega_IT_T, r_req_T)
    if v_req_T is not None:
        v_ref_T = v_ref_T + v_req_T
    return r_e_C, v_TC_C - D_CT @ v_ref_T


def reference_acceleration(D_CT, omega_IT_T, r_req_T, v_req_T, a_req_T) -> np.ndarray:
    """Inertial acceleration of the reference point, in {C} [m/s^2].

    ``a = D_CT (a_req + 2 w x v_req + w x (w x r_req))`` for a target turning
    at a constant rate ``w = omega_IT_T`` (the estimator gives no angular
    acceleration). The centripetal term matters for a rotating target
    (1 deg/s at 18 m: 5.5 mm/s^2, ten times the transfer's acceleration).
    """
    w = omega_IT_T
    a_T = a_req_T + 2.0 * cross(w, v_req_T) + cross(w, cross(w, r_req_T))
    return D_CT @ a_T


def los_error(r_CT_C: np.ndarray, r_LOS_C: np.ndarray) -> tuple[float, np.ndarray]:
    """Line-of-sight angle and error quaternion (eqs. 12-15).

    Parameters
    ----------
    r_CT_C : (3,) ndarray
        Chaser->target position in {C} [m]; the paper's ``r^C_C = -r_CT_C``.
    r_LOS_C : (3,) ndarray
        Boresight direction in {C} (``[0, -1, 0]``).

    Returns
    -------
    theta_LOS : float
        ``arccos(-r_C . r_LOS / (|r_C| |r_LOS|))`` [rad], in ``[0, pi]``.
    q_e : (4,) ndarray
        ``[lambda sin(theta/2), cos(theta/2)]`` (scalar-last) with
        ``lambda = -(r_C x r_LOS) / |r_C x r_LOS| = (r_CT x r_LOS)/|...|``:
        the rotation that takes the target direction onto the boresight,
        i.e. the chaser's attitude *error* w.r.t. a pointing attitude, in the
        project's convention (vector part = +sin(angle/2) * axis of the
        chaser's rotation away from the pointing attitude).

    References
    ----------
    Terui, eqs. (12)-(15).
    """
    r_C = -r_CT_C
    nr, nl = math.sqrt(r_C @ r_C), math.sqrt(r_LOS_C @ r_LOS_C)
    cos_t = -(r_C @ r_LOS_C) / (nr * nl)
    theta = math.acos(min(1.0, max(-1.0, cos_t)))
    c = -cross(r_C, r_LOS_C)
    nc = math.sqrt(c @ c)
    if nc > 1e-12 * nr * nl:
        lam = c / nc
    else:
        # target exactly on (theta = 0) or opposite (theta = pi) the boresight:
        # any axis normal to the boresight serves; pick the one most normal.
        trial = np.eye(3)[int(np.argmin(np.abs(r_LOS_C)))]
        lam = cross(r_LOS_C, trial)
        lam = lam / math.sqrt(lam @ lam)
    half = 0.5 * theta
    return theta, np.array([*(lam * math.sin(half)), math.cos(half)])


def attitude_surface(omega_e_C, q_e, q_TC, k_a1: float, k_a2: float) -> np.ndarray:
    """Attitude sliding surface (eq. 11).

    ``S_a = omega_e + k_a1 q_e,vec sgn(q_e,w) + k_a2 q_TC,y sgn(q_TC,w) e_y``.

    Parameters
    ----------
    omega_e_C : (3,) ndarray
        Rate error in {C} [rad/s] (eq. 16).
    q_e : (4,) ndarray
        LOS error quaternion from :func:`los_error`.
    q_TC : (4,) ndarray
        Attitude of {T} w.r.t. {C} (scalar-last, normalised). Its vector part is
        ``+sin(phi/2) n`` for a chaser turned by ``phi`` about ``n`` away from
        {T}: the sign for which ``S_a = 0`` drives the error to zero. The
        paper's ``q_CT vector(2,1)`` is this second (Y, LOS-axis) element; the
        project's ``q_CT = inverse(q_TC)`` has the opposite vector sign.
    k_a1, k_a2 : float
        Slopes of the LOS and roll terms [rad/s].

    Returns
    -------
    (3,) ndarray
        ``S_a`` in {C} [rad/s].

    References
    ----------
    Terui, eq. (11).
    """
    S = omega_e_C + (k_a1 * sgn(q_e[3])) * q_e[:3]
    return S + (k_a2 * q_TC[1] * sgn(q_TC[3])) * _E2


def rate_reference(D_CT, omega_IT_T, r_CT_C, v_TC_C, r_LOS_C, los_rate: bool) -> np.ndarray:
    """Rate reference of the chaser in {C}; ``omega_e = omega_IC_C - this``.

    Parameters
    ----------
    D_CT : (3, 3) ndarray
        Rotation {T} -> {C}.
    omega_IT_T : (3,) ndarray
        Target rate w.r.t. {I}, in {T} [rad/s].
    r_CT_C, v_TC_C : (3,) ndarray
        Relative position [m] and velocity [m/s] in {C}.
    r_LOS_C : (3,) ndarray
        Boresight direction in {C}, unit.
    los_rate : bool
        ``False``: the paper's eq. 16, ``D_CT omega_IT_T``. ``True``: across
        the boresight use the rate of the line of sight
        ``r x dr/dt / |r|^2`` (``r = r_CT``, ``dr/dt = -v_TC``), along it
        keep the target's rate (the roll reference). For a chaser at rest in
        {T} both are equal; during a transfer the LOS turns and the paper's
        form lags by ``rate / (k_a1/2)``.

    Returns
    -------
    (3,) ndarray
        Reference angular velocity in {C} [rad/s].

    References
    ----------
    Terui, eq. (16).
    """
    w_T_C = D_CT @ omega_IT_T
    if not los_rate:
        return w_T_C
    w_los = cross(r_CT_C, -v_TC_C) / (r_CT_C @ r_CT_C)
    diff = w_los - w_T_C
    return w_T_C + diff - (diff @ r_LOS_C) * r_LOS_C
