"""The ICP fit's attitude covariance (Hessian) against the scatter of ICP itself."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.estimator.fit_covariance import INFLATION, fit_attitude_covariance
from rpo.blocks.estimator.icp import IcpConfig, icp
from rpo.blocks.frames import dcm

CONFIG = IcpConfig()
Q_TC = Rotation.from_euler("xyz", [20, -35, 50], degrees=True).as_quat()
R_CT = np.array([0.3, -25.0, 0.2])


def _box_faces(rng: np.random.Generator, n: int = 1200) -> tuple[np.ndarray, np.ndarray]:
    """Points and normals on three faces of a 3 x 2 x 1.5 m box (the corner seen from +x+y+z), in {T}."""
    half = np.array([1.5, 1.0, 0.75])
    pts, nrm = [], []
    for axis in range(3):
        p = rng.uniform(-half, half, (n // 3, 3))
        p[:, axis] = half[axis]
        pts.append(p)
        nrm.append(np.tile(np.eye(3)[axis], (n // 3, 1)))
    return np.vstack(pts), np.vstack(nrm)


def _measured(model_T, normals_T, sigma, rng):
    """The model points in {C} at the true pose, moved along their normals by N(0, sigma^2)."""
    noisy_T = model_T + normals_T * rng.normal(0.0, sigma, (len(model_T), 1))
    return R_CT + noisy_T @ dcm(Q_TC)  # p_C = r_CT_C + D_CT X_T, D_CT = D_TC^T


def test_hessian_covariance_matches_the_scatter_of_icp():
    # independent reference: the sample covariance of ICP's own attitude over 150 noise draws
    rng = np.random.default_rng(11)
    model_T, normals_T = _box_faces(rng)
    sigma, errors, covs = 0.02, [], []
    # run to the least-squares minimum (no T_E stop, which ends on the flat bottom early),
    # from a start 1 deg and 5 cm off
    converge = IcpConfig(tolerance=0.0, max_iterations=30)
    q0 = (Rotation.from_rotvec(np.radians([1.0, -0.5, 0.7])) * Rotation.from_quat(Q_TC)).as_quat()
    for _ in range(150):
        points_C = _measured(model_T, normals_T, sigma, rng)
        res = icp(points_C, model_T, normals_T, q0, R_CT + [0.05, 0.0, -0.03], converge)
        assert res.ok, res.reason
        # error rotation in {T}: D_TC(fit) = exp([e x]) D_TC(true)
        errors.append((Rotation.from_quat(res.q_TC) * Rotation.from_quat(Q_TC).inv()).as_rotvec())
        covs.append(fit_attitude_covariance(points_C, res.q_TC, res.r_CT_C, model_T, normals_T, CONFIG))
    scatter = np.cov(np.array(errors).T)
    predicted = np.mean(covs, axis=0) / INFLATION**2  # the Hessian part, before the correlation factor
    # the scatter's NEES under the prediction: 3 (chi2_3) for a right covariance; 150 draws give
    # a mean known to +-0.3 (1 sigma). Measured 2.6: the Hessian is slightly conservative, as ICP's
    # gate drops the worst pairs of each draw
    nees = np.mean([e @ np.linalg.solve(predicted, e) for e in errors])
    assert 2.0 <= nees <= 3.6, nees
    # the scale: each principal variance within a factor 1.6 (measured 1.08-1.49)
    ratio = np.linalg.eigvalsh(predicted) / np.linalg.eigvalsh(scatter)
    assert np.all((ratio > 1 / 1.6) & (ratio < 1.6)), ratio


def test_one_plane_leaves_its_normal_rotation_large_not_infinite():
    rng = np.random.default_rng(3)
    model_T, normals_T = _box_faces(rng)
    face = normals_T[:, 2] > 0.5  # only the +z face: rotation about z_T is not observed
    points_C = _measured(model_T[face], normals_T[face], 0.02, rng)
    R = fit_attitude_covariance(points_C, Q_TC, R_CT, model_T[face], normals_T[face], CONFIG)
    assert np.all(np.isfinite(R))
    assert R[2, 2] > 1e3 * max(R[0, 0], R[1, 1])


def test_covariance_grows_with_the_noise_and_falls_with_the_points():
    rng = np.random.default_rng(5)
    model_T, normals_T = _box_faces(rng)
    var = {}
    for sigma, n in ((0.02, 1200), (0.08, 1200), (0.02, 300)):
        keep = rng.permutation(len(model_T))[:n]
        pts = _measured(model_T[keep], normals_T[keep], sigma, rng)
        var[sigma, n] = np.trace(fit_attitude_covariance(pts, Q_TC, R_CT, model_T, normals_T, CONFIG))
    # s^2 (A^T A)^-1: x16 for 4x the noise, x4 for a quarter of the points (sampling: +-25 %)
    assert 12.0 <= var[0.08, 1200] / var[0.02, 1200] <= 20.0
    assert 3.0 <= var[0.02, 300] / var[0.02, 1200] <= 5.0


def test_too_few_pairs_give_none():
    rng = np.random.default_rng(1)
    model_T, normals_T = _box_faces(rng)
    assert fit_attitude_covariance(_measured(model_T[:5], normals_T[:5], 0.01, rng), Q_TC, R_CT,
                                   model_T, normals_T, CONFIG) is None
