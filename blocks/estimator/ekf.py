"""The estimator's position and attitude Kalman filters (Terui, eqs. 4-5).

Position (eq. 4): state ``X_p = [r_TC_H, v_TC_H]`` with the CW model of
:mod:`rpo.blocks.estimator.models`; measurement ``r_CT_C = -D_CH r_TC_H`` from
ICP, ``D_CH = D_CI D_HI^T`` from the chaser's own attitude and the Hill frame.
The measurement is linear in the state, so filterpy's :class:`KalmanFilter`
is the exact filter (an EKF would linearise a linear model).

Attitude (eq. 5): state ``X_a = [q_TI, omega_IT_T]`` as a multiplicative
(error-state) filter: a reference ``(q_TI_ref, omega_ref)`` propagated with
Euler's equations, and a 6-state error ``[dtheta, domega]`` with
``D_TI = exp(-[dtheta x]) D_TI_ref`` held in a filterpy ``KalmanFilter``.
Why not a 7-state additive quaternion EKF: the unit-norm constraint makes its
covariance singular (one direction has no uncertainty), and additive updates
leave the unit sphere. The error state has exactly three attitude degrees of
freedom. Beyond filterpy: the reference propagation, the rotation-vector
residual and the reset of the error into the reference after each update.

The paper's difference terms ``Delta r_CT_C`` and ``Delta q_TC`` are not fused
as separate measurements: they are linear combinations of the current and the
previous measurement, so fusing them as independent white measurements would
count each image's noise twice and make the filter inconsistent. Their
information (the rate) reaches the filters through the dynamics, which carry
velocity and angular velocity in the state (see docs/blocks/estimator.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator._filterpy import KalmanFilter  # filterpy's, without scipy.stats (start-up)
from rpo.blocks.estimator.attitude_propagation import AttitudeModel
from rpo.blocks.estimator.models import cw_discrete, omega_HI_H
from rpo.blocks.frames import canonical, compose, inverse, skew


@dataclass(frozen=True)
class Innovation:
    """One measurement's innovation and its normalised square (NIS)."""

    y: np.ndarray  #: (3,) innovation
    S: np.ndarray  #: (3, 3) innovation covariance
    nis: float  #: y^T S^-1 y, chi-square with 3 dof for a consistent filter


def _innovation(y: np.ndarray, H: np.ndarray, P: np.ndarray, R: np.ndarray) -> Innovation:
    S = H @ P @ H.T + R
    return Innovation(y, S, float(y @ np.linalg.solve(S, y)))


@dataclass(frozen=True)
class PositionState:
    """Snapshot of the position filter."""

    x: np.ndarray  #: (6,) [r_TC_H (m), v_TC_H (m/s)] in {H}
    P: np.ndarray  #: (6, 6) covariance


class PositionFilter:
    """Relative position filter of eq. 4 on filterpy's ``KalmanFilter``.

    Parameters
    ----------
    n : float
        Mean motion of the target orbit [rad/s].
    q_acc : float
        Power spectral density of unmodelled acceleration per axis
        (thrust error, differential perturbations) [m^2/s^3].
    """

    def __init__(self, n: float, q_acc: float) -> None:
        self.n = float(n)
        self.q_acc = float(q_acc)
        self._W_HI = skew(omega_HI_H(self.n))  # [omega_HI_H x]
        self.kf = KalmanFilter(dim_x=6, dim_z=3, dim_u=3)
        self.kf.x = np.zeros(6)

    def initialize(self, r_TC_H: np.ndarray, v_TC_H: np.ndarray, P0: np.ndarray) -> None:
        """Set the state [m, m/s] in {H} and the (6, 6) covariance."""
        self.kf.x = np.concatenate([r_TC_H, v_TC_H]).astype(float)
        self.kf.P = np.array(P0, dtype=float)

    @property
    def x(self) -> np.ndarray:
        """(6,) state ``[r_TC_H, v_TC_H]`` [m, m/s] in {H}."""
        return self.kf.x

    @property
    def P(self) -> np.ndarray:
        """(6, 6) covariance."""
        return self.kf.P

    def predict(self, dt: float, a_H: np.ndarray) -> None:
        """Propagate over ``dt`` [s] with the chaser's specific force ``a_H`` [m/s^2] held.

        The CW model is linear time-invariant: ``Phi, Gamma, Qd`` are cached per
        ``dt`` (:func:`~rpo.blocks.estimator.models.cw_discrete`) and the
        prediction is the same ``x = Phi x + Gamma a``, ``P = Phi P Phi^T + Qd``
        as filterpy's ``KalmanFilter.predict``, written out: filterpy's
        bookkeeping (prior copies, argument checks) costs ~20 us a call, four
        times the maths, and this runs at every control step.
        """
        if dt <= 0.0:
            return
        Phi, Gamma, Qd = cw_discrete(self.n, self.q_acc, float(dt))
        kf = self.kf
        kf.x = Phi @ kf.x + Gamma @ a_H
        kf.P = Phi @ kf.P @ Phi.T + Qd

    @staticmethod
    def H(D_CH: np.ndarray) -> np.ndarray:
        """(3, 6) measurement matrix of ``r_CT_C = -D_CH r_TC_H``."""
        return np.hstack([-D_CH, np.zeros((3, 3))])

    def predicted_measurement(self, D_CH: np.ndarray) -> np.ndarray:
        """Predicted ``r_CT_C`` [m] in {C} (eq. 4's ``Y_p(k+1|k)``)."""
        return -(D_CH @ self.kf.x[:3])  # H x without building H (runs every step)

    def velocity_C(self, D_CH: np.ndarray) -> np.ndarray:
        """``v_TC_C``: inertial derivative of ``r_C - r_T`` in {C} [m/s]."""
        r, v = self.kf.x[:3], self.kf.x[3:]
        return D_CH @ (v + self._W_HI @ r)  # [omega_HI x] r; np.cross costs ~15 us on (3,) vectors

    def covariance_C(self, D_CH: np.ndarray) -> np.ndarray:
        """(6, 6) covariance of ``[r_CT_C, v_TC_C]`` (exact linear map of the state)."""
        J = np.zeros((6, 6))
        J[:3, :3] = -D_CH
        J[3:, :3] = D_CH @ self._W_HI
        J[3:, 3:] = D_CH
        return J @ self.kf.P @ J.T

    def innovation(self, r_CT_C: np.ndarray, D_CH: np.ndarray, R: np.ndarray) -> Innovation:
        """Innovation of a measured ``r_CT_C`` [m] with covariance ``R`` [m^2] in {C}."""
        H = self.H(D_CH)
        return _innovation(np.asarray(r_CT_C, dtype=float) - H @ self.kf.x, H, self.kf.P, R)

    def update(self, r_CT_C: np.ndarray, D_CH: np.ndarray, R: np.ndarray) -> None:
        """Fuse a measured ``r_CT_C`` [m] in {C} (filterpy's Joseph-form update)."""
        self.kf.update(np.asarray(r_CT_C, dtype=float), R=R, H=self.H(D_CH))

    def snapshot(self) -> PositionState:
        """Copy of the state for the latency history."""
        return PositionState(self.kf.x.copy(), self.kf.P.copy())

    def restore(self, s: PositionState) -> None:
        """Return to a snapshot."""
        self.kf.x = s.x.copy()
        self.kf.P = s.P.copy()


def attitude_error(q_TI: np.ndarray, q_TI_ref: np.ndarray) -> np.ndarray:
    """Error rotation vector ``dtheta`` with ``D_TI = exp(-[dtheta x]) D_TI_ref``.

    Parameters
    ----------
    q_TI, q_TI_ref : (4,) ndarray
        Attitude and reference attitude {I}->{T}, scalar-last.

    Returns
    -------
    (3,) ndarray
        ``dtheta`` [rad] in {T} (small-angle: the rotation from the reference
        to the attitude, about {T} axes).
    """
    return -(Rotation.from_quat(q_TI) * Rotation.from_quat(q_TI_ref).inv()).as_rotvec()


@dataclass(frozen=True)
class AttitudeState:
    """Snapshot of the attitude filter."""

    q_TI: np.ndarray  #: (4,) reference attitude
    omega_IT_T: np.ndarray  #: (3,) reference rate [rad/s]
    P: np.ndarray  #: (6, 6) error covariance [rad^2, rad^2/s^2]


class AttitudeFilter:
    """Target attitude filter of eq. 5 (multiplicative error state).

    Parameters
    ----------
    I_T : (3, 3) ndarray
        Target inertia in {T} [kg m^2].
    q_alpha : float
        Power spectral density of unmodelled angular acceleration per axis
        (torques, inertia error) [rad^2/s^3].
    """

    _H = np.hstack([np.eye(3), np.zeros((3, 3))])

    def __init__(self, I_T: np.ndarray, q_alpha: float) -> None:
        self.I_T = np.array(I_T, dtype=float)
        self.q_alpha = float(q_alpha)
        self.model = AttitudeModel(self.I_T, self.q_alpha)
        self.q_TI = np.array([0.0, 0.0, 0.0, 1.0])
        self.omega_IT_T = np.zeros(3)
        self.kf = KalmanFilter(dim_x=6, dim_z=3)
        self.kf.x = np.zeros(6)
        self.kf.H = self._H

    def initialize(self, q_TI: np.ndarray, omega_IT_T: np.ndarray, P0: np.ndarray) -> None:
        """Set the reference attitude, rate [rad/s] in {T} and the (6, 6) error covariance."""
        self.q_TI = canonical(q_TI)
        self.omega_IT_T = np.array(omega_IT_T, dtype=float)
        self.kf.x = np.zeros(6)
        self.kf.P = np.array(P0, dtype=float)

    @property
    def P(self) -> np.ndarray:
        """(6, 6) covariance of ``[dtheta (rad, in {T}), domega (rad/s, in {T})]``."""
        return self.kf.P

    def predict(self, dt: float) -> None:
        """Propagate the reference (Euler + kinematics) and the error covariance over ``dt`` [s].

        Both on the same sub-steps (:class:`~rpo.blocks.estimator.attitude_propagation.AttitudeModel`),
        so a fast tumble over a long step keeps the covariance consistent; the
        error mean stays zero between resets, so only ``P`` moves.
        """
        if dt <= 0.0:
            return
        self.q_TI, self.omega_IT_T, self.kf.P = self.model.propagate(self.q_TI, self.omega_IT_T, self.kf.P, dt)

    def predicted_q_TC(self, q_CI: np.ndarray) -> np.ndarray:
        """Predicted ``q_TC`` (``D_TC = D_TI D_CI^T``), eq. 5's ``Y_a(k+1|k)``."""
        return compose(self.q_TI, inverse(q_CI))

    def innovation(self, q_TI_meas: np.ndarray, R: np.ndarray) -> Innovation:
        """Innovation (rotation vector, rad, {T}) of a measured ``q_TI``."""
        return _innovation(attitude_error(q_TI_meas, self.q_TI), self._H, self.kf.P, R)

    def update(self, q_TI_meas: np.ndarray, R: np.ndarray) -> None:
        """Fuse a measured ``q_TI`` with (3, 3) covariance ``R`` [rad^2], then reset.

        The reset moves the estimated error into the reference and zeroes it;
        its second-order effect on the covariance (a rotation by half the
        correction) is neglected, as corrections are small against 1 rad.
        """
        self.kf.update(attitude_error(q_TI_meas, self.q_TI), R=R)
        dtheta, domega = self.kf.x[:3], self.kf.x[3:]
        self.q_TI = canonical((Rotation.from_rotvec(-dtheta) * Rotation.from_quat(self.q_TI)).as_quat())
        self.omega_IT_T = self.omega_IT_T + domega
        self.kf.x = np.zeros(6)

    def snapshot(self) -> AttitudeState:
        """Copy of the state for the latency history."""
        return AttitudeState(self.q_TI.copy(), self.omega_IT_T.copy(), self.kf.P.copy())

    def restore(self, s: AttitudeState) -> None:
        """Return to a snapshot."""
        self.q_TI = s.q_TI.copy()
        self.omega_IT_T = s.omega_IT_T.copy()
        self.kf.x = np.zeros(6)
        self.kf.P = s.P.copy()
