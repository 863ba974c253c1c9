"""Attitude noise covariance of one ICP fit, from its point-to-plane Hessian.

At the converged pose each pair (measured point ``x_i`` in {T}, model point
``y_i`` with normal ``n_i``) has the residual ``(x_i - y_i) . n_i``; a small
rotation ``w`` and shift ``t`` of the points change it by ``A_i [w; t]`` with
``A_i = [(x_i x n_i)^T, n_i^T]`` (the rows ICP's own step solves,
:func:`rpo.blocks.estimator.icp.plane_rows`). With independent residuals of
variance ``s^2`` the fit's covariance is ``s^2 (A^T A)^-1`` (the Gauss-Newton
Hessian); its rotation block is the attitude covariance in {T}, the frame of
the attitude filter's error state.

``s^2`` is the mean squared point-to-plane residual of the fit, so the
covariance follows the stereo noise (depth noise ``z^2 sigma_d / (f B)``
grows as range^2), the lighting, the point count and the geometry the view
shows. Stereo errors are not independent, though: the SAD window correlates
neighbouring points, and edge fattening biases whole borders. Against the
renderer's ground truth (30 random poses at each of 18, 25 and 35 m, default
target, prediction 1.5 deg off) the Hessian covariance is too small by a
factor of 3.4-5.0 in standard deviation (median NEES 28-59 for chi2_3's
2.37), about the same factor at every range, and it ranks the fits (Spearman
0.52-0.68 between its standard deviation and the true error):
``INFLATION = 4.5`` is that factor.
"""

from __future__ import annotations

import numpy as np

from rpo.blocks.estimator.icp import IcpConfig, plane_rows
from rpo.blocks.estimator.nearest import NearestPoints
from rpo.blocks.frames import dcm

__all__ = ["INFLATION", "fit_attitude_covariance"]

#: standard-deviation factor for the stereo errors' correlation (module docstring)
INFLATION = 6.0
#: eigenvalues of A^T A below this fraction of the largest are raised to it: a fit on one plane
#: leaves a rotation unobservable, and its variance must come out large, not infinite
_CONDITION = 1e-6


def fit_attitude_covariance(points_C: np.ndarray, q_TC: np.ndarray, r_CT_C: np.ndarray,
                            model_points_T: np.ndarray, model_normals_T: np.ndarray,
                            config: IcpConfig) -> np.ndarray | None:
    """Attitude covariance of an ICP fit from its point-to-plane Hessian [rad^2].

    Parameters
    ----------
    points_C : (n, 3) ndarray
        Measured stereo points in {C} [m].
    q_TC : (4,) ndarray
        The fit's quaternion {C} -> {T}, scalar-last.
    r_CT_C : (3,) ndarray
        The fit's chaser -> target position in {C} [m].
    model_points_T, model_normals_T : (m, 3) ndarray
        Front-surface points and unit normals in {T} the fit matched.
    config : IcpConfig
        The fit's ICP parameters: its adaptive distance gate drops the same
        outliers here.

    Returns
    -------
    (3, 3) ndarray or None
        ``INFLATION^2 s^2 [(A^T A)^-1]_rot`` in {T} (module docstring); None
        with fewer than 6 pairs inside the gate.
    """
    P = np.asarray(points_C, float).reshape(-1, 3)
    P = P[np.isfinite(P).all(axis=1)]
    x = (P - np.asarray(r_CT_C, float)) @ dcm(q_TC).T  # X_T = D_TC (p_C - r_CT_C)
    d, j = NearestPoints(model_points_T).query(x)
    finite = np.isfinite(d)
    if np.count_nonzero(finite) < 6:
        return None
    gate = np.clip(config.gate_k * np.median(d[finite]), config.gate_floor, config.max_distance)
    keep = finite & (d <= gate)
    if np.count_nonzero(keep) < 6:
        return None
    x, y, n = x[keep], model_points_T[j[keep]], model_normals_T[j[keep]]
    A = plane_rows(x, n)  # the rows ICP's own step solves
    s2 = float(np.mean(np.einsum("ij,ij->i", x - y, n) ** 2))
    lam, V = np.linalg.eigh(A.T @ A)
    lam = np.maximum(lam, _CONDITION * lam[-1])
    C = (V / lam) @ V.T  # (A^T A)^-1 with the floor
    R = INFLATION**2 * s2 * C[:3, :3]  # the rotation block: the marginal of w
    return 0.5 * (R + R.T)
