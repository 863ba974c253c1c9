"""Attitude filter propagation: torque-free reference and error covariance, sub-stepped.

One call moves the multiplicative filter's reference ``(q_TI, omega_IT_T)``
and its (6, 6) error covariance over ``dt``. Both are sub-stepped on the same
grid so that a fast tumble (10 deg/s per axis) over a whole image period
(5 s) is propagated as accurately as a slow one over a control step:

* reference: classical RK4 on Euler's equations and the quaternion
  kinematics, at most ``max_angle`` rad of rotation per sub-step (local error
  ~1e-10 rad at 0.02 rad);
* covariance: per sub-step, the error-state matrix ``A`` of
  :func:`rpo.blocks.estimator.models.attitude_error_matrix` is taken at the
  sub-step's start rate and discretised exactly for that ``A`` by Van Loan's
  method; a single ``expm(A(omega_0) dt)`` over 5 s at 10 deg/s would freeze
  a rate that turns by ~1 rad in {T} (2 % of the covariance off, against
  3e-4 sub-stepped).

Why written out on floats and truncated series instead of ``solve_ivp`` and
``scipy.linalg.expm``: this runs at every control step (25-50 times per image)
and the budget is 50 us per filter predict (issue 13). ``solve_ivp`` costs
~1 ms per call and filterpy's ``predict`` ~20 us of bookkeeping; a small
numpy operation costs ~1 us, a Python float operation ~0.05 us. So the
reference runs on floats, and the Van Loan exponent is one small matmul to
build (it is linear in ``(h, h omega)``) and a Taylor-Horner polynomial
without scaling: the sub-steps keep the non-nilpotent part of ``A h`` below
``RHO_MAX`` (the coupling ``dtheta' = domega`` is nilpotent, so that part of
the series ends by itself), and the order is chosen from ``rho`` for a
relative error below 1e-12 (tests compare with ``scipy.linalg.expm``).
"""

from __future__ import annotations

import math

import numpy as np

from rpo.blocks.rotation_kernels import quat_rate

__all__ = ["AttitudeModel", "RHO_MAX", "rk4_step"]

RHO_MAX = 0.1  #: largest (|omega| + ||J||) h per covariance sub-step [rad]


def _euler(w: tuple, I: tuple, I_inv: tuple) -> tuple[float, float, float]:
    """Torque-free Euler equations ``I w' = -w x (I w)`` on floats (row-major 3x3 tuples)."""
    w0, w1, w2 = w
    h0 = I[0] * w0 + I[1] * w1 + I[2] * w2
    h1 = I[3] * w0 + I[4] * w1 + I[5] * w2
    h2 = I[6] * w0 + I[7] * w1 + I[8] * w2
    c0, c1, c2 = w2 * h1 - w1 * h2, w0 * h2 - w2 * h0, w1 * h0 - w0 * h1  # -(w x h)
    return (I_inv[0] * c0 + I_inv[1] * c1 + I_inv[2] * c2,
            I_inv[3] * c0 + I_inv[4] * c1 + I_inv[5] * c2,
            I_inv[6] * c0 + I_inv[7] * c1 + I_inv[8] * c2)


def rk4_step(q: tuple, w: tuple, h: float, I: tuple, I_inv: tuple) -> tuple[tuple, tuple]:
    """One classical RK4 step of ``(q_TI, omega_IT_T)``, quaternion renormalised.

    Written out per component: tuple comprehensions cost ~1 us each here.
    """
    a, b = 0.5 * h, h / 6.0
    q0, q1, q2, q3 = q
    w0, w1, w2 = w
    k1q, k1w = quat_rate(q, w), _euler(w, I, I_inv)
    s = (q0 + a * k1q[0], q1 + a * k1q[1], q2 + a * k1q[2], q3 + a * k1q[3])
    v = (w0 + a * k1w[0], w1 + a * k1w[1], w2 + a * k1w[2])
    k2q, k2w = quat_rate(s, v), _euler(v, I, I_inv)
    s = (q0 + a * k2q[0], q1 + a * k2q[1], q2 + a * k2q[2], q3 + a * k2q[3])
    v = (w0 + a * k2w[0], w1 + a * k2w[1], w2 + a * k2w[2])
    k3q, k3w = quat_rate(s, v), _euler(v, I, I_inv)
    s = (q0 + h * k3q[0], q1 + h * k3q[1], q2 + h * k3q[2], q3 + h * k3q[3])
    v = (w0 + h * k3w[0], w1 + h * k3w[1], w2 + h * k3w[2])
    k4q, k4w = quat_rate(s, v), _euler(v, I, I_inv)
    q0 += b * (k1q[0] + 2.0 * (k2q[0] + k3q[0]) + k4q[0])
    q1 += b * (k1q[1] + 2.0 * (k2q[1] + k3q[1]) + k4q[1])
    q2 += b * (k1q[2] + 2.0 * (k2q[2] + k3q[2]) + k4q[2])
    q3 += b * (k1q[3] + 2.0 * (k2q[3] + k3q[3]) + k4q[3])
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return ((q0 / n, q1 / n, q2 / n, q3 / n),
            (w0 + b * (k1w[0] + 2.0 * (k2w[0] + k3w[0]) + k4w[0]),
             w1 + b * (k1w[1] + 2.0 * (k2w[1] + k3w[1]) + k4w[1]),
             w2 + b * (k1w[2] + 2.0 * (k2w[2] + k3w[2]) + k4w[2])))


def _taylor_order(rho: float, tol: float = 1e-12) -> int:
    """Smallest Taylor order K with ``rho^(K-2) / (K+1)! <= tol`` (4..12).

    The first dropped term of the Van Loan series, relative to the
    ``h^3`` leading term of the attitude block of ``Qd`` (module docstring).
    """
    for K, rho_K in _ORDER_LIMITS:
        if rho <= rho_K:
            return K
    return 12


# (K, largest rho for order K), from rho^(K-2) / (K+1)! = 1e-12: one comparison per order at run time
_ORDER_LIMITS = tuple((K, (1e-12 * math.factorial(K + 1)) ** (1.0 / (K - 2))) for K in range(4, 12))


class AttitudeModel:
    """Torque-free rigid body with the error-state covariance, for one inertia.

    Parameters
    ----------
    I_T : (3, 3) ndarray
        Target inertia in {T} [kg m^2], symmetric positive definite.
    q_alpha : float
        Power spectral density of the unmodelled angular acceleration per
        axis [rad^2/s^3].
    max_angle : float
        Largest rotation per RK4 sub-step of the reference [rad].
    """

    def __init__(self, I_T: np.ndarray, q_alpha: float, max_angle: float = 0.02) -> None:
        self.I_T = np.array(I_T, dtype=float)
        self.I_inv = np.linalg.inv(self.I_T)
        self._I = tuple(float(v) for v in self.I_T.ravel())
        self._I_inv = tuple(float(v) for v in self.I_inv.ravel())
        self.max_angle = float(max_angle)
        # ||J|| <= 2 cond(I) |omega| (J of attitude_error_matrix): bounds the sub-step's rho
        self._rho_per_rate = 1.0 + 2.0 * float(np.linalg.cond(self.I_T, 1))
        # The Van Loan matrix M = [[-A, G Qc G^T], [0, A^T]] h is linear in (h, h omega):
        # M = [h, h w0, h w1, h w2] @ basis, one small matmul per sub-step instead of ~12 ops.
        basis = [self._van_loan_matrix(None, float(q_alpha))]
        basis += [self._van_loan_matrix(np.eye(3)[i], 0.0) for i in range(3)]
        self._basis = np.array([b.ravel() for b in basis])  # (4, 144)
        self._right = np.eye(12)[:, 6:]  # only exp(M)'s right block column is needed
        self._horner: dict[int, tuple[float, list[np.ndarray]]] = {}

    def _van_loan_matrix(self, e: np.ndarray | None, q_alpha: float) -> np.ndarray:
        """Van Loan matrix for h = 1: its constant part (``e`` None) or the part linear in ``omega = e``."""
        M = np.zeros((12, 12))
        if e is None:
            M[:3, 3:6] = -np.eye(3)  # -A: the dtheta' = domega coupling
            M[3:6, 9:] = q_alpha * np.eye(3)  # G Qc G^T
            M[9:, 6:9] = np.eye(3)  # A^T
            return M
        A = self.error_matrix(tuple(e))
        A[:3, 3:] = 0.0  # the constant coupling is in the constant part
        M[:6, :6] = -A
        M[6:, 6:] = A.T
        return M

    def _coefficients(self, K: int) -> tuple[float, list[np.ndarray]]:
        """``1/K!`` and the Horner terms ``(K!/j!) [0; I]``, j = K-1..0, of the order-K series."""
        if K not in self._horner:
            f = math.factorial(K)
            self._horner[K] = (1.0 / f, [(f // math.factorial(j)) * self._right for j in range(K - 1, -1, -1)])
        return self._horner[K]

    def substeps(self, omega_IT_T: np.ndarray, dt: float) -> int:
        """Number of sub-steps for ``dt`` [s] at the rate ``omega_IT_T`` [rad/s]."""
        rate = math.hypot(*omega_IT_T)
        n = max(rate * dt / self.max_angle, rate * dt * self._rho_per_rate / RHO_MAX)
        return max(1, int(math.ceil(n - 1e-12)))

    def error_matrix(self, w: tuple) -> np.ndarray:
        """(6, 6) error-state matrix at the rate ``w`` (as ``models.attitude_error_matrix``)."""
        wx, wy, wz = (float(v) for v in w)
        W = np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])
        h = self.I_T @ np.array([wx, wy, wz])
        H = np.array([[0.0, -h[2], h[1]], [h[2], 0.0, -h[0]], [-h[1], h[0], 0.0]])
        A = np.zeros((6, 6))
        A[:3, :3] = -W
        A[:3, 3:] = np.eye(3)
        A[3:, 3:] = self.I_inv @ (H - W @ self.I_T)
        return A

    def discretize(self, w: tuple, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``Phi = expm(A(w) h)`` and ``E12`` with ``Qd = Phi E12`` (Van Loan, Taylor-Horner).

        Valid while ``rho = (|w| + ||J||) h`` is below :data:`RHO_MAX`
        (:meth:`substeps` ensures it); the order follows from ``rho``.
        """
        M = (np.array((h, h * w[0], h * w[1], h * w[2])) @ self._basis).reshape(12, 12)
        rate = math.hypot(*w)
        scale, terms = self._coefficients(_taylor_order(rate * h * self._rho_per_rate))
        B = self._right  # Horner on the right block column, integer coefficients K!/j!
        for c in terms:
            B = M @ B + c
        return (B[6:] * scale).T, B[:6] * scale

    def propagate(self, q_TI: np.ndarray, omega_IT_T: np.ndarray, P: np.ndarray | None,
                  dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Reference and error covariance over ``dt`` [s].

        Parameters
        ----------
        q_TI : (4,) ndarray
            Reference attitude {I}->{T}, scalar-last.
        omega_IT_T : (3,) ndarray
            Reference rate in {T} [rad/s].
        P : (6, 6) ndarray or None
            Covariance of ``[dtheta, domega]`` [rad^2, rad^2/s^2]; None: the
            reference only.
        dt : float
            Step [s], ``>= 0``.

        Returns
        -------
        q_TI : (4,) ndarray
            Unit quaternion at ``t + dt`` (not sign-canonicalised).
        omega_IT_T : (3,) ndarray
            Rate at ``t + dt`` [rad/s].
        P : (6, 6) ndarray or None
            Covariance at ``t + dt`` (symmetrised), None if ``P`` was None.
        """
        q = tuple(np.asarray(q_TI, dtype=float).tolist())  # Python floats: ~20x cheaper per operation here
        w = tuple(np.asarray(omega_IT_T, dtype=float).tolist())
        if dt <= 0.0:
            return np.array(q), np.array(w), None if P is None else np.array(P, dtype=float)
        n_sub = self.substeps(w, dt)
        h = dt / n_sub
        for _ in range(n_sub):
            if P is not None:
                # A at the sub-step's start rate, as the filter always did over a whole step: a
                # slow tumble (one sub-step) keeps its results to round-off. At 10 deg/s over 5 s
                # this is 3e-4 of the covariance off a finite-difference Jacobian; the sub-step's
                # mean rate would give 1.5e-6, not needed against q_alpha's own uncertainty.
                Phi, E12 = self.discretize(w, h)
                P = Phi @ (P @ Phi.T + E12)  # Phi P Phi^T + Qd with Qd = Phi E12
            q, w = rk4_step(q, w, h, self._I, self._I_inv)
        if P is not None:
            P = 0.5 * (P + P.T)
        return np.array(q), np.array(w), P
