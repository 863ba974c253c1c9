"""Horn's closed-form absolute orientation with unit quaternions.

Horn (1987), ref. [2] of Terui: the rotation that best maps a point set {y_i}
onto {p_i} (least squares, p_i ~ R y_i + t) is the unit quaternion that is the
eigenvector of the largest eigenvalue of a symmetric 4x4 matrix N built from
the cross-covariance of the centred sets; t follows from the centroids.

Written here with numpy (``numpy.linalg.eigh``) because it is the paper's
method and a 4x4 symmetric eigenproblem is a few lines. scipy's
``Rotation.align_vectors`` solves the same problem by Kabsch's SVD and is an
equivalent alternative; the tests cross-check the two.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["horn_absolute_orientation"]


def horn_absolute_orientation(y: np.ndarray, p: np.ndarray, weights: np.ndarray | None = None
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation minimising sum w_i |p_i - (R y_i + t)|^2.

    Parameters
    ----------
    y : (n, 3) ndarray
        Source points (e.g. model points in {T}) [m].
    p : (n, 3) ndarray
        Target points (e.g. measured points in {C}) [m], paired with ``y``.
    weights : (n,) ndarray, optional
        Non-negative weights (default 1).

    Returns
    -------
    R : (3, 3) ndarray
        Proper rotation (det +1), e.g. ``D_CT``.
    t : (3,) ndarray
        Translation [m], e.g. ``r_CT_C``.

    References
    ----------
    B. K. P. Horn, "Closed-form solution of absolute orientation using unit
    quaternions", J. Opt. Soc. Am. A 4(4), 629-642, 1987, §4.
    """
    y = np.asarray(y, dtype=float)
    p = np.asarray(p, dtype=float)
    w = np.ones(len(y)) if weights is None else np.asarray(weights, dtype=float)
    w = w / w.sum()
    y_bar = w @ y
    p_bar = w @ p
    S = (y - y_bar).T @ ((p - p_bar) * w[:, None])  # S[a, b] = sum w y'_a p'_b (Horn's M)
    (Sxx, Sxy, Sxz), (Syx, Syy, Syz), (Szx, Szy, Szz) = S
    N = np.array([
        [Sxx + Syy + Szz, Syz - Szy, Szx - Sxz, Sxy - Syx],
        [Syz - Szy, Sxx - Syy - Szz, Sxy + Syx, Szx + Sxz],
        [Szx - Sxz, Sxy + Syx, -Sxx + Syy - Szz, Syz + Szy],
        [Sxy - Syx, Szx + Sxz, Syz + Szy, -Sxx - Syy + Szz],
    ])
    _, vecs = np.linalg.eigh(N)  # ascending eigenvalues: the last is the largest
    q0, qx, qy, qz = vecs[:, -1]  # Horn's quaternion is scalar-first
    R = Rotation.from_quat([qx, qy, qz, q0]).as_matrix()
    t = p_bar - R @ y_bar
    return R, t
