"""Attitude filter propagation at a fast tumble (issue 11 part 5): 10 deg/s per
axis over a 5 s image period, against solve_ivp of the torque-free rigid body,
a finite-difference Jacobian and scipy's matrix exponential."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm as scipy_expm
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from rpo.blocks.estimator.attitude_propagation import RHO_MAX, AttitudeModel
from rpo.blocks.estimator.ekf import AttitudeFilter, attitude_error
from rpo.blocks.estimator.models import attitude_error_matrix, euler_rhs, propagate_attitude
from rpo.blocks.frames import quat_rate

I_T = np.array([[850.0, 20.0, -10.0], [20.0, 1100.0, 15.0], [-10.0, 15.0, 1300.0]])
FAST = np.deg2rad([10.0, -10.0, 10.0])  # rad/s, the largest rate on every axis
Q0 = Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_quat()


def _truth(q0: np.ndarray, w0: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Independent reference: DOP853 on the 7-state torque-free body, tight tolerances."""
    I_inv = np.linalg.inv(I_T)

    def rhs(_t, s):
        return np.concatenate([quat_rate(s[:4], s[4:]), euler_rhs(s[4:], I_T, I_inv)])

    y = solve_ivp(rhs, (0.0, dt), np.concatenate([q0, w0]), rtol=1e-12, atol=1e-13, method="DOP853").y[:, -1]
    return y[:4] / np.linalg.norm(y[:4]), y[4:]


@pytest.mark.parametrize("steps", [1, 25])
def test_filter_reference_at_10_deg_s_matches_solve_ivp(steps):
    # one 5 s predict (an estimator stepping at the image rate) or 25 of 0.2 s (the closed loop)
    f = AttitudeFilter(I_T, 1e-9)
    f.initialize(Q0, FAST, 1e-4 * np.eye(6))
    for _ in range(steps):
        f.predict(5.0 / steps)
    q_ref, w_ref = _truth(Q0, FAST, 5.0)
    # 1e-8 rad: RK4 at <= 0.02 rad per sub-step, ~60 sub-steps; the body turns ~1.5 rad
    assert np.linalg.norm(attitude_error(f.q_TI, q_ref)) < 1e-8
    np.testing.assert_allclose(f.omega_IT_T, w_ref, atol=1e-10)


def _error_map(x0: np.ndarray, dt: float) -> np.ndarray:
    """End error ``[dtheta, domega]`` of a body started at error ``x0`` from the reference (solve_ivp)."""
    q_ref, w_ref = _truth(Q0, FAST, dt)
    q0 = (Rotation.from_rotvec(-x0[:3]) * Rotation.from_quat(Q0)).as_quat()  # D_TI = exp(-[dtheta x]) D_ref
    q, w = _truth(q0, FAST + x0[3:], dt)
    return np.concatenate([attitude_error(q, q_ref), w - w_ref])


def test_covariance_matches_finite_difference_jacobian_at_10_deg_s():
    # without process noise P(t+dt) = F P0 F^T with F the Jacobian of the true
    # error map; F by central differences on solve_ivp (truncation ~eps^2)
    dt, eps = 5.0, 1e-6
    F = np.column_stack([(_error_map(eps * e, dt) - _error_map(-eps * e, dt)) / (2 * eps) for e in np.eye(6)])
    P0 = np.diag([0.02] * 3 + [0.005] * 3) ** 2
    for steps in (1, 25):
        f = AttitudeFilter(I_T, 0.0)
        f.initialize(Q0, FAST, P0)
        for _ in range(steps):
            f.predict(dt / steps)
        ref = F @ P0 @ F.T
        # 5e-4 of the largest element: A frozen at each sub-step's start rate is first order in the
        # rate's change over a sub-step (measured 3.0e-4 for 1 call, 2.3e-4 for 25; the filter
        # before, one expm per 0.2 s step: 9.2e-4)
        np.testing.assert_allclose(f.P, ref, atol=5e-4 * np.abs(ref).max())
    # the frozen-rate model (one expm of A(omega_0) over 5 s, the filter before) is off by far more
    Phi = scipy_expm(attitude_error_matrix(FAST, I_T) * dt)
    assert np.abs(Phi @ P0 @ Phi.T - ref).max() > 1e-2 * np.abs(ref).max()


@pytest.mark.parametrize("rate_deg", [0.0, 1.0, 10.0])
@pytest.mark.parametrize("dt", [0.1, 0.2, 5.0])
def test_discretization_matches_scipy_van_loan(rate_deg, dt):
    m = AttitudeModel(I_T, 1e-9)
    w = np.deg2rad(rate_deg) * np.array([1.0, -1.0, 1.0])
    n_sub = m.substeps(w, dt)
    h = dt / n_sub
    assert n_sub == 1 or 0.5 * RHO_MAX < np.linalg.norm(w) * h * m._rho_per_rate <= RHO_MAX
    Phi, E12 = m.discretize(tuple(w), h)
    A = attitude_error_matrix(w, I_T)
    M = np.zeros((12, 12))
    M[:6, :6], M[:6, 6:], M[6:, 6:] = -A, np.diag([0.0] * 3 + [1e-9] * 3), A.T
    E = scipy_expm(M * h)
    np.testing.assert_allclose(Phi, E[6:, 6:].T, rtol=0, atol=1e-13)
    Qd_ref = E[6:, 6:].T @ E[:6, 6:]
    np.testing.assert_allclose(Phi @ E12, Qd_ref, rtol=0, atol=1e-11 * np.abs(Qd_ref).max())


def test_attitude_filter_consistent_at_10_deg_s():
    # NEES of the attitude filter on a fast, noisy tumble, an image every 5 s, control step 0.2 s
    q_alpha, sig, n_runs, n_meas = 1e-9, np.deg2rad(1.0), 20, 12
    nees = np.zeros((n_runs, n_meas))
    for seed in range(n_runs):
        rng = np.random.default_rng(seed)
        q, w = Rotation.random(random_state=seed).as_quat(), FAST + rng.normal(0, 0.005, 3)
        f = AttitudeFilter(I_T, q_alpha)
        f.initialize((Rotation.from_rotvec(-rng.normal(0, 0.02, 3)) * Rotation.from_quat(q)).as_quat(),
                     w + rng.normal(0, 0.005, 3), np.diag([0.02] * 3 + [0.005] * 3) ** 2)
        for k in range(n_meas):
            for _ in range(25):
                q, w = propagate_attitude(q, w, I_T, 0.2)
                w = w + rng.normal(0, np.sqrt(q_alpha * 0.2), 3)
                f.predict(0.2)
            z = (Rotation.from_rotvec(rng.normal(0, sig, 3)) * Rotation.from_quat(q)).as_quat()
            f.update(z, sig**2 * np.eye(3))
            e = np.concatenate([attitude_error(q, f.q_TI), w - f.omega_IT_T])
            nees[seed, k] = e @ np.linalg.solve(f.P, e)
    lo, hi = chi2.ppf([0.005, 0.995], n_runs * n_meas * 6) / (n_runs * n_meas)
    assert lo <= nees.mean() <= hi, f"ANEES {nees.mean():.2f} outside [{lo:.2f}, {hi:.2f}]"
