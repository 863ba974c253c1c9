"""The one set of frame and quaternion helpers (see ``docs/conventions.md``).

Convention, used everywhere in rpo-cosim:

* A quaternion is an ``(4,)`` array **scalar-last** ``[x, y, z, w]``, exactly
  scipy's :class:`~scipy.spatial.transform.Rotation` ``as_quat()`` order.
* ``q_AB`` is the attitude of {A} relative to {B}: it maps coordinates in {B}
  to coordinates in {A}, ``v_A = D_AB @ v_B`` with ``D_AB = dcm(q_AB)``.
  So the paper's ``q_TI`` ("from {I} to {T}") gives ``D_TI`` and ``q_TC``
  gives ``D_TC = D_CT.T``.
* ``omega_IT_T`` is the angular velocity of {T} relative to {I}, in {T};
  kinematics ``dD_TI/dt = -[omega_IT_T x] D_TI``.
* Quaternions are kept with ``w >= 0`` at block outputs (sign canonical).

scipy's ``Rotation`` is the reference implementation. :func:`dcm`,
:func:`compose` and :func:`quat_rate` sit in per-step paths where constructing
a ``Rotation`` costs ~25 us a call (10x the arithmetic), so they wrap the
float formulas of :mod:`rpo.blocks.rotation_kernels` (scipy has no rate at all);
``tests/blocks/test_frames.py`` checks each against scipy.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks import rotation_kernels as rk

IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])


def dcm(q_AB: np.ndarray) -> np.ndarray:
    """Direction cosine matrix ``D_AB`` of the quaternion ``q_AB`` (normalised first)."""
    return np.array(rk.dcm_rows(rk.canonical(tuple(map(float, q_AB))))).reshape(3, 3)


def quat(D_AB: np.ndarray) -> np.ndarray:
    """Quaternion ``q_AB`` (scalar-last, ``w >= 0``) of the matrix ``D_AB``."""
    return canonical(Rotation.from_matrix(D_AB).as_quat())


def canonical(q: np.ndarray) -> np.ndarray:
    """Normalised quaternion with a non-negative scalar part."""
    return np.array(rk.canonical(tuple(map(float, q))))


def compose(q_AB: np.ndarray, q_BC: np.ndarray) -> np.ndarray:
    """``q_AC`` from ``q_AB`` and ``q_BC`` (so ``D_AC = D_AB @ D_BC``): Hamilton product."""
    return np.array(rk.compose(tuple(map(float, q_AB)), tuple(map(float, q_BC))))


def inverse(q_AB: np.ndarray) -> np.ndarray:
    """``q_BA`` from ``q_AB``."""
    q = np.asarray(q_AB, dtype=float)
    return canonical(np.array([-q[0], -q[1], -q[2], q[3]]))


def angle_between(q1: np.ndarray, q2: np.ndarray) -> float:
    """Rotation angle of ``q1^-1 q2`` in radians, in ``[0, pi]``."""
    return float((Rotation.from_quat(q1).inv() * Rotation.from_quat(q2)).magnitude())


def angles_between(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angles [rad] of ``q1[k]^-1 q2[k]`` over ``(N, 4)`` arrays, NaN where ``|q1[k]| < 0.5``.

    The vector form of :func:`angle_between` for recorded series: one scipy
    call instead of two ``Rotation`` objects a row. A quaternion of norm < 0.5
    is an estimator output not yet set (zeros), not an attitude.
    """
    q1, q2 = np.atleast_2d(np.asarray(q1, float)), np.atleast_2d(np.asarray(q2, float))
    out = np.full(q1.shape[0], np.nan)
    ok = np.linalg.norm(q1, axis=1) >= 0.5
    if ok.any():
        out[ok] = (Rotation.from_quat(q1[ok]).inv() * Rotation.from_quat(q2[ok])).magnitude()
    return out


def quat_rate(q_AB: np.ndarray, omega_BA_A: np.ndarray) -> np.ndarray:
    """Time derivative of ``q_AB`` for body {A} turning at ``omega_BA_A``.

    ``dq/dt = 0.5 * [-omega, 0] (x) q`` (Hamilton product, scalar-last),
    equivalent to ``dD_AB/dt = -[omega x] D_AB``.
    """
    return np.array(rk.quat_rate(tuple(map(float, q_AB)), tuple(map(float, omega_BA_A))))


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[v x]``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
