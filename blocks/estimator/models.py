"""Process models of the estimator's two filters (Terui, eqs. 4-5).

* Relative translation: the Clohessy-Wiltshire (Hill) linear model of the
  chaser relative to the target in {H} (X radial outward, Y along-track,
  Z orbit normal), driven by the chaser's known thrust.
* Target attitude: Euler's equations of a torque-free rigid body with inertia
  ``I_T`` and the quaternion kinematics of ``rpo.blocks.frames``, plus the
  linearised error dynamics of the multiplicative error state.

Discretisation is exact for the linear parts (matrix exponential, Van Loan's
method for the process noise), so the filters stay consistent at any step.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from rpo.blocks.estimator.attitude_propagation import rk4_step
from rpo.blocks.frames import skew


def cw_matrices(n: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous Clohessy-Wiltshire model ``x' = A x + B a``.

    Parameters
    ----------
    n : float
        Mean motion of the target's circular orbit [rad/s].

    Returns
    -------
    A : (6, 6) ndarray
        State matrix for ``x = [r_TC_H, v_TC_H]`` [m, m/s], {H} axes
        X radial, Y along-track, Z orbit normal.
    B : (6, 3) ndarray
        Input matrix of the chaser's specific force ``a_H`` [m/s^2] in {H}.
    """
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3, 0] = 3.0 * n * n
    A[3, 4] = 2.0 * n
    A[4, 3] = -2.0 * n
    A[5, 2] = -n * n
    B = np.vstack([np.zeros((3, 3)), np.eye(3)])
    return A, B


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix (scaling and squaring, Taylor).

    Written here instead of calling ``scipy.linalg.expm`` because that one
    runs on scipy's bundled OpenBLAS, whose worker threads contend with
    numba's (the renderer's) on a 2-core machine: measured 22 us per 12x12
    call alone, 130 us to 3 ms in a process that has rendered. numpy's small
    matmuls do not suffer. Accuracy: the scaled norm is <= 0.5 and the Taylor
    series is cut at order 12, a relative error below 1e-15; a test compares
    with scipy.

    Parameters
    ----------
    M : (n, n) ndarray
        Matrix (here at most 12 x 12, norm of order 1).

    Returns
    -------
    (n, n) ndarray
        ``exp(M)``.
    """
    norm = float(np.max(np.sum(np.abs(M), axis=0))) if M.size else 0.0
    s = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = M / (2.0 ** s)
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 13):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def van_loan(A: np.ndarray, B: np.ndarray, G: np.ndarray, Qc: np.ndarray, dt: float):
    """Exact zero-order-hold discretisation with white process noise.

    Van Loan (1978): one matrix exponential gives the transition matrix, the
    held-input matrix and the process noise covariance of
    ``x' = A x + B u + G w`` with ``E[w w^T] = Qc delta(t)``.

    Parameters
    ----------
    A : (n, n) ndarray
        State matrix.
    B : (n, m) ndarray
        Input matrix of the held input (zero-order hold over ``dt``).
    G : (n, p) ndarray
        Noise input matrix.
    Qc : (p, p) ndarray
        Power spectral density of ``w``.
    dt : float
        Step [s], ``>= 0``.

    Returns
    -------
    Phi : (n, n) ndarray
        Transition matrix ``expm(A dt)``.
    Gamma : (n, m) ndarray
        ``int_0^dt expm(A s) ds B``.
    Qd : (n, n) ndarray
        Discrete process noise covariance (symmetrised).
    """
    n, m = A.shape[0], B.shape[1]
    # noise: [[-A, G Qc G^T], [0, A^T]] -> Qd = Phi * upper-right block
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = G @ Qc @ G.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    if not np.any(B):
        return Phi, np.zeros((n, m)), 0.5 * (Qd + Qd.T)
    # held input: [[A, B], [0, 0]]
    N = np.zeros((n + m, n + m))
    N[:n, :n] = A
    N[:n, n:] = B
    Gamma = expm(N * dt)[:n, n:]
    return Phi, Gamma, 0.5 * (Qd + Qd.T)


@lru_cache(maxsize=64)
def cw_discrete(n: float, q_acc: float, dt: float):
    """Cached discrete CW model for one step (the block's step rarely changes).

    Parameters
    ----------
    n : float
        Mean motion [rad/s].
    q_acc : float
        Power spectral density of the unmodelled acceleration, per axis
        [m^2/s^3].
    dt : float
        Step [s].

    Returns
    -------
    Phi, Gamma, Qd : ndarray
        See :func:`van_loan`; read-only arrays (shared by the cache).
    """
    A, B = cw_matrices(n)
    out = van_loan(A, B, B, q_acc * np.eye(3), dt)
    for arr in out:
        arr.setflags(write=False)
    return out


def omega_HI_H(n: float) -> np.ndarray:
    """Angular velocity of {H} relative to {I}, in {H}: ``[0, 0, n]`` [rad/s]."""
    return np.array([0.0, 0.0, n])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~15 us of axis handling per call on (3,) vectors; this
    # runs 4 times per RK4 sub-step, so it is written out
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def euler_rhs(omega_IT_T: np.ndarray, I_T: np.ndarray, I_T_inv: np.ndarray) -> np.ndarray:
    """Torque-free Euler equations ``I w' = -w x (I w)`` [rad/s^2] in {T}."""
    return I_T_inv @ (-_cross(omega_IT_T, I_T @ omega_IT_T))


def propagate_attitude(q_TI: np.ndarray, omega_IT_T: np.ndarray, I_T: np.ndarray,
                       dt: float, max_angle: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Propagate a torque-free rigid body over ``dt`` (the EKF reference).

    Classical fixed-step RK4 on ``(q_TI, omega_IT_T)`` with sub-steps of at
    most ``max_angle`` rad of rotation (the kernel the attitude filter uses,
    :func:`rpo.blocks.estimator.attitude_propagation.rk4_step`): written out
    rather than calling ``solve_ivp`` because it runs at every estimator step
    and the ~1 ms call overhead of ``solve_ivp`` would dominate; at 0.02 rad
    per sub-step the local error is ~1e-10 rad, far below any measurement noise.

    Parameters
    ----------
    q_TI : (4,) ndarray
        Target attitude {I}->{T}, scalar-last.
    omega_IT_T : (3,) ndarray
        Target angular velocity relative to {I}, in {T} [rad/s].
    I_T : (3, 3) ndarray
        Target inertia about its centre of mass, in {T} [kg m^2].
    dt : float
        Step [s].
    max_angle : float
        Largest rotation per RK4 sub-step [rad].

    Returns
    -------
    q_TI : (4,) ndarray
        Unit quaternion at ``t + dt`` (not sign-canonicalised).
    omega_IT_T : (3,) ndarray
        Angular velocity at ``t + dt`` [rad/s].
    """
    if dt <= 0.0:
        return np.array(q_TI, dtype=float), np.array(omega_IT_T, dtype=float)
    I_T = np.asarray(I_T, dtype=float)
    I_f = tuple(float(v) for v in I_T.ravel())
    I_inv = tuple(float(v) for v in np.linalg.inv(I_T).ravel())
    n_sub = max(1, int(np.ceil(np.linalg.norm(omega_IT_T) * dt / max_angle)))
    h = dt / n_sub
    q = tuple(float(v) for v in q_TI)
    w = tuple(float(v) for v in omega_IT_T)
    for _ in range(n_sub):
        q, w = rk4_step(q, w, h, I_f, I_inv)
    return np.array(q), np.array(w)


def attitude_error_matrix(omega_IT_T: np.ndarray, I_T: np.ndarray) -> np.ndarray:
    """Linearised dynamics of the attitude error state ``[dtheta, domega]``.

    With the true attitude ``D_TI = exp(-[dtheta x]) D_TI_ref`` and
    ``omega = omega_ref + domega``:
    ``dtheta' = -[omega_ref x] dtheta + domega`` and
    ``domega' = I^-1 ([(I omega_ref) x] - [omega_ref x] I) domega``.

    Parameters
    ----------
    omega_IT_T : (3,) ndarray
        Reference angular velocity [rad/s] in {T}.
    I_T : (3, 3) ndarray
        Target inertia [kg m^2] in {T}.

    Returns
    -------
    (6, 6) ndarray
        Continuous-time error-state matrix.
    """
    A = np.zeros((6, 6))
    A[:3, :3] = -skew(omega_IT_T)
    A[:3, 3:] = np.eye(3)
    A[3:, 3:] = np.linalg.solve(I_T, skew(I_T @ omega_IT_T) - skew(omega_IT_T) @ I_T)
    return A
