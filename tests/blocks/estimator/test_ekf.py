"""Position and attitude filters: models against analytic references, and
NEES/NIS consistency by Monte Carlo on simulated measurements."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.estimator.ekf import AttitudeFilter, PositionFilter, attitude_error
from rpo.blocks.estimator.models import cw_discrete, euler_rhs, expm, propagate_attitude, van_loan
from rpo.blocks.frames import quat_rate, skew

N_ORBIT = mean_motion(R_E + 500e3)
I_T = np.array([[850.0, 20.0, -10.0], [20.0, 1100.0, 15.0], [-10.0, 15.0, 1300.0]])


def test_mean_motion_period_500km():
    # circular orbit at 500 km: period 94.6 min (Vallado, table of LEO periods)
    assert 2 * np.pi / mean_motion(R_E + 500e3) / 60 == pytest.approx(94.62, abs=0.02)


def test_cw_transition_matches_closed_form():
    # Clohessy-Wiltshire closed-form solution, x radial, y along-track, z normal
    n, t = N_ORBIT, 600.0
    x0 = np.array([10.0, -20.0, 5.0, 0.01, -0.02, 0.03])
    Phi, _, _ = cw_discrete(n, 0.0, t)
    s, c = np.sin(n * t), np.cos(n * t)
    x, y, z, vx, vy, vz = x0
    ref = np.array([
        (4 - 3 * c) * x + s / n * vx + 2 / n * (1 - c) * vy,
        6 * (s - n * t) * x + y - 2 / n * (1 - c) * vx + (4 * s - 3 * n * t) / n * vy,
        c * z + s / n * vz,
        3 * n * s * x + c * vx + 2 * s * vy,
        -6 * n * (1 - c) * x - 2 * s * vx + (4 * c - 3) * vy,
        -n * s * z + c * vz,
    ])
    np.testing.assert_allclose(Phi @ x0, ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("scale", [1e-3, 0.3, 2.0, 40.0])
def test_expm_matches_scipy(scale):
    from scipy.linalg import expm as scipy_expm

    M = scale * np.random.default_rng(1).normal(size=(12, 12))
    np.testing.assert_allclose(expm(M), scipy_expm(M), rtol=1e-11, atol=1e-13 * np.abs(scipy_expm(M)).max())


def test_van_loan_double_integrator():
    # n -> 0: white acceleration on a double integrator, known closed forms
    q, dt = 2e-4, 3.0
    A = np.zeros((2, 2)); A[0, 1] = 1.0
    B = np.array([[0.0], [1.0]])
    Phi, Gamma, Qd = van_loan(A, B, B, np.array([[q]]), dt)
    np.testing.assert_allclose(Phi, [[1, dt], [0, 1]], atol=1e-12)
    np.testing.assert_allclose(Gamma[:, 0], [dt**2 / 2, dt], rtol=1e-12)
    np.testing.assert_allclose(Qd, q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), rtol=1e-10)


def test_attitude_propagation_matches_solve_ivp_and_conserves():
    q0 = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_quat()
    w0 = np.array([0.03, -0.05, 0.08])
    q, w = propagate_attitude(q0, w0, I_T, 60.0)

    def rhs(_t, s):
        return np.concatenate([quat_rate(s[:4], s[4:]), euler_rhs(s[4:], I_T, np.linalg.inv(I_T))])

    ref = solve_ivp(rhs, (0, 60.0), np.concatenate([q0, w0]), rtol=1e-11, atol=1e-12, method="DOP853").y[:, -1]
    q_ref = ref[:4] / np.linalg.norm(ref[:4])
    assert attitude_error(q, q_ref) @ attitude_error(q, q_ref) < (1e-7) ** 2
    # torque-free: energy and inertial angular momentum are conserved
    np.testing.assert_allclose(w @ I_T @ w, w0 @ I_T @ w0, rtol=1e-9)
    h_I0 = Rotation.from_quat(q0).inv().apply(I_T @ w0)  # D_IT = D_TI^T
    h_I = Rotation.from_quat(q).inv().apply(I_T @ w)
    np.testing.assert_allclose(h_I, h_I0, rtol=1e-8, atol=1e-8)


def _bounds(n_runs: int, dof: int, p: float = 0.95) -> tuple[float, float]:
    a = (1 - p) / 2
    return chi2.ppf(a, n_runs * dof) / n_runs, chi2.ppf(1 - a, n_runs * dof) / n_runs


# --- position filter Monte Carlo -----------------------------------------
Q_ACC = 1e-7  # m^2/s^3
R_POS_C = np.diag([0.05, 0.15, 0.05]) ** 2  # depth along -Y_C is the noisy axis
P0_POS = np.diag([0.5, 0.5, 0.5, 0.02, 0.02, 0.02]) ** 2


def _D_CH(t: float) -> np.ndarray:
    # the chaser slowly turns: the measurement matrix is time-varying
    return Rotation.from_rotvec([0.01 * t, 0.3, -0.002 * t]).as_matrix()


def _position_run(seed: int, n_meas: int = 40, dt: float = 1.0, every: int = 5, coast: range = range(0)):
    rng = np.random.default_rng(seed)
    Phi, Gamma, Qd = cw_discrete(N_ORBIT, Q_ACC, dt)
    Lq = np.linalg.cholesky(Qd)
    x = np.array([0.0, 18.7, 0.0, 0.0, 0.0, 0.0])
    f = PositionFilter(N_ORBIT, Q_ACC)
    f.initialize(x[:3] + rng.normal(0, 0.5, 3), x[3:] + rng.normal(0, 0.02, 3), P0_POS)
    nees, nis, coast_err = [], [], []
    for k in range(1, n_meas * every + 1):
        a_H = 1e-3 * np.array([np.sin(0.01 * k), 0.5, -np.cos(0.02 * k)])
        x = Phi @ x + Gamma @ a_H + Lq @ rng.standard_normal(6)
        f.predict(dt, a_H)
        if k % every:
            continue
        if k // every in coast:
            coast_err.append((x - f.x, f.P.copy()))
            continue
        D = _D_CH(k * dt)
        z = -D @ x[:3] + rng.multivariate_normal(np.zeros(3), R_POS_C)
        inn = f.innovation(z, D, R_POS_C)
        f.update(z, D, R_POS_C)
        np.testing.assert_allclose(inn.y, f.kf.y)  # our innovation is filterpy's
        e = x - f.x
        nees.append(e @ np.linalg.solve(f.P, e))
        nis.append(inn.nis)
    return np.array(nees), np.array(nis), coast_err


def test_position_filter_nees_nis_consistent():
    n_runs = 40
    runs = [_position_run(seed) for seed in range(n_runs)]
    nees = np.array([r[0] for r in runs])  # (runs, time)
    nis = np.array([r[1] for r in runs])
    lo, hi = _bounds(n_runs, 6)
    inside = np.mean((nees.mean(0) >= lo) & (nees.mean(0) <= hi))
    assert inside >= 0.85, f"ANEES inside the 95% bounds at only {inside:.0%} of times"
    # NIS is white for a consistent filter: pooled over runs and times
    lo, hi = _bounds(nis.size, 3)
    assert lo <= nis.mean() <= hi


def test_position_coast_30s_within_3_sigma():
    # images every 5 s, then none for 30 s (6 missed images): the error stays
    # inside the predicted covariance and that covariance grows
    errs = []
    for seed in range(30):
        *_, coast = _position_run(100 + seed, n_meas=30, coast=range(21, 27))
        e, P = coast[-1]  # end of the 30 s gap
        errs.append(np.abs(e) / np.sqrt(np.diag(P)))
        assert np.trace(coast[-1][1]) > np.trace(coast[0][1])
    errs = np.array(errs)
    assert np.mean(errs <= 3.0) >= 0.97


# --- attitude filter Monte Carlo -----------------------------------------
Q_ALPHA = 1e-9  # rad^2/s^3
SIG_ATT = np.deg2rad(1.0)
P0_ATT = np.diag([0.05] * 3 + [0.01] * 3) ** 2


def _attitude_run(seed: int, n_meas: int = 30, dt: float = 1.0, every: int = 5, coast: range = range(0)):
    rng = np.random.default_rng(seed)
    q = Rotation.random(random_state=seed).as_quat()
    w = np.array([0.02, -0.03, 0.05]) + rng.normal(0, 0.005, 3)
    f = AttitudeFilter(I_T, Q_ALPHA)
    f.initialize((Rotation.from_rotvec(-rng.normal(0, 0.05, 3)) * Rotation.from_quat(q)).as_quat(),
                 w + rng.normal(0, 0.01, 3), P0_ATT)
    R = SIG_ATT**2 * np.eye(3)
    nees, nis, coast_err = [], [], []
    for k in range(1, n_meas * every + 1):
        # truth: the same torque-free body (propagator checked above against
        # solve_ivp) with white angular-acceleration kicks of PSD Q_ALPHA
        for _ in range(2):
            q, w = propagate_attitude(q, w, I_T, dt / 2)
            w = w + rng.normal(0, np.sqrt(Q_ALPHA * dt / 2), 3)
        f.predict(dt)
        if k % every:
            continue
        e = np.concatenate([attitude_error(q, f.q_TI), w - f.omega_IT_T])
        if k // every in coast:
            coast_err.append((e, f.P.copy()))
            continue
        z = (Rotation.from_rotvec(rng.normal(0, SIG_ATT, 3)) * Rotation.from_quat(q)).as_quat()
        inn = f.innovation(z, R)
        f.update(z, R)
        e = np.concatenate([attitude_error(q, f.q_TI), w - f.omega_IT_T])
        nees.append(e @ np.linalg.solve(f.P, e))
        nis.append(inn.nis)
    return np.array(nees), np.array(nis), coast_err


def test_attitude_filter_nees_nis_consistent():
    n_runs = 40
    runs = [_attitude_run(seed) for seed in range(n_runs)]
    nees = np.array([r[0] for r in runs])
    nis = np.array([r[1] for r in runs])
    lo, hi = _bounds(n_runs, 6)
    inside = np.mean((nees.mean(0) >= lo) & (nees.mean(0) <= hi))
    assert inside >= 0.85, f"ANEES inside the 95% bounds at only {inside:.0%} of times"
    lo, hi = _bounds(nis.size, 3)
    assert lo <= nis.mean() <= hi
    # and it is accurate: final attitude error well below the 1 deg measurement noise
    assert np.median(np.sqrt(nees[:, -1])) < 4


def test_attitude_coast_30s_within_3_sigma():
    errs = []
    for seed in range(30):
        *_, coast = _attitude_run(200 + seed, n_meas=26, coast=range(20, 26))
        e, P = coast[-1]
        errs.append(np.abs(e) / np.sqrt(np.diag(P)))
        assert np.trace(coast[-1][1][:3, :3]) > np.trace(coast[0][1][:3, :3])
    assert np.mean(np.array(errs) <= 3.0) >= 0.97


def test_attitude_error_convention():
    # D_TI = exp(-[dtheta x]) D_TI_ref, and the filter's predicted q_TC = q_TI (x) q_CI^-1
    ref = Rotation.random(random_state=3)
    dtheta = np.array([0.01, -0.02, 0.03])
    true = Rotation.from_rotvec(-dtheta) * ref
    np.testing.assert_allclose(attitude_error(true.as_quat(), ref.as_quat()), dtheta, atol=1e-12)
    # first order: D_TI ~ (I - [dtheta x]) D_TI_ref
    approx = (np.eye(3) - skew(dtheta)) @ ref.as_matrix()
    np.testing.assert_allclose(true.as_matrix(), approx, atol=2e-3)
    f = AttitudeFilter(I_T, Q_ALPHA)
    f.initialize(true.as_quat(), np.zeros(3), P0_ATT)
    q_CI = Rotation.random(random_state=4)
    D_TC = f.predicted_q_TC(q_CI.as_quat())
    np.testing.assert_allclose(Rotation.from_quat(D_TC).as_matrix(), true.as_matrix() @ q_CI.as_matrix().T, atol=1e-12)
