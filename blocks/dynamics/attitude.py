"""Rigid-body attitude dynamics: Euler's equations with internal momentum.

Scalar (float) code for the same reason as :mod:`rpo.blocks.dynamics.orbit`:
it runs four times per 0.1 s step.
"""

from __future__ import annotations

import numpy as np

Vec = tuple[float, float, float]
Mat = tuple[float, ...]


def euler_rates(w: Vec, I: Mat, I_inv: Mat, torque: Vec, h_int: Vec) -> Vec:
    """Angular acceleration of a rigid body carrying internal momentum.

    ``I dw/dt = T - w x (I w + h_int)``: the gyroscopic term uses the total
    angular momentum, body plus wheels. With reaction wheels, ``torque`` is
    the wheels' reaction on the body and ``d h_int/dt = -torque``, so the
    total ``I w + h_int`` changes only through external torques.

    Parameters
    ----------
    w : tuple of 3 float
        Body angular velocity relative to {I}, in body axes [rad/s].
    I, I_inv : tuple of 9 float
        Inertia about the centre of mass in body axes [kg m^2] and its
        inverse, row-major (``I`` includes the wheels' transverse inertia).
    torque : tuple of 3 float
        Torque on the body, body axes [N m].
    h_int : tuple of 3 float
        Internal (wheel) angular momentum, body axes [N m s].

    Returns
    -------
    tuple of 3 float
        ``dw/dt`` in body axes [rad/s^2].
    """
    wx, wy, wz = w
    Hx = I[0] * wx + I[1] * wy + I[2] * wz + h_int[0]
    Hy = I[3] * wx + I[4] * wy + I[5] * wz + h_int[1]
    Hz = I[6] * wx + I[7] * wy + I[8] * wz + h_int[2]
    mx = torque[0] - (wy * Hz - wz * Hy)
    my = torque[1] - (wz * Hx - wx * Hz)
    mz = torque[2] - (wx * Hy - wy * Hx)
    return (I_inv[0] * mx + I_inv[1] * my + I_inv[2] * mz,
            I_inv[3] * mx + I_inv[4] * my + I_inv[5] * mz,
            I_inv[6] * mx + I_inv[7] * my + I_inv[8] * mz)


def inertia_problems(name: str, values: np.ndarray) -> list[str]:
    """Why a 9-element inertia parameter is not a physical inertia tensor.

    Checks symmetry (to 1e-9 relative), positive definiteness and the
    triangle inequality of the principal moments (``I1 + I2 >= I3``; a
    tensor that breaks it belongs to no mass distribution).

    Parameters
    ----------
    name : str
        Parameter name, quoted in the messages.
    values : (9,) ndarray
        Row-major inertia matrix [kg m^2].

    Returns
    -------
    list of str
        One message per problem, each naming the parameter and its value;
        empty when the tensor is valid.
    """
    M = np.asarray(values, dtype=float).reshape(3, 3)
    shown = np.round(M, 9).tolist()
    scale = max(float(np.abs(M).max()), 1e-300)
    if np.abs(M - M.T).max() > 1e-9 * scale:
        return [f"{name} must be symmetric, got {shown}"]
    eig = np.linalg.eigvalsh(M)
    if eig[0] <= 0.0:
        return [f"{name} must be positive definite, got {shown} (eigenvalues {np.round(eig, 9).tolist()})"]
    if eig[0] + eig[1] < eig[2] * (1.0 - 1e-12):
        return [f"{name} violates the triangle inequality I1 + I2 >= I3, got principal moments "
                f"{np.round(eig, 9).tolist()}"]
    return []


def inertia_tuples(values: np.ndarray) -> tuple[Mat, Mat]:
    """Inertia and its inverse as row-major 9-tuples (symmetrised)."""
    M = np.asarray(values, dtype=float).reshape(3, 3)
    M = 0.5 * (M + M.T)
    return tuple(M.reshape(-1).tolist()), tuple(np.linalg.inv(M).reshape(-1).tolist())
