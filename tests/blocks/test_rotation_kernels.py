"""The scalar quaternion kernels against scipy's Rotation, the reference (blocks.frames wraps them)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rpo.blocks import frames
from rpo.blocks import rotation_kernels as rk


def _random_quats(n, seed):
    qs = Rotation.random(n, random_state=seed).as_quat()
    # include the awkward cases: identity, 180 deg turns about each axis, w < 0
    extra = np.array([[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                      [0.6, 0.8, 0, 1e-9], [0.1, 0.2, 0.3, -0.9]], dtype=float)
    extra /= np.linalg.norm(extra, axis=1, keepdims=True)
    return np.vstack([qs, extra])


@pytest.mark.parametrize("q", _random_quats(40, 3))
def test_dcm_rows_matches_scipy(q):
    np.testing.assert_allclose(np.reshape(rk.dcm_rows(tuple(q)), (3, 3)), Rotation.from_quat(q).as_matrix(),
                               atol=1e-14)


@pytest.mark.parametrize("q", _random_quats(40, 4))
def test_quat_from_rows_round_trip(q):
    got = rk.quat_from_rows(tuple(frames.dcm(q).reshape(-1)))
    assert got[3] >= 0.0
    np.testing.assert_allclose(got, frames.quat(frames.dcm(q)), atol=1e-12)
    assert frames.angle_between(np.array(got), q) < 1e-12


def test_compose_inv_and_matvec_match_scipy():
    qa, qb = _random_quats(30, 5), _random_quats(30, 6)
    for q1, q2 in zip(qa, qb):
        expected = (Rotation.from_quat(q1) * Rotation.from_quat(q2).inv()).as_quat()
        expected = -expected if expected[3] < 0 else expected
        got = np.array(rk.compose_inv(tuple(q1), tuple(q2)))
        np.testing.assert_allclose(got, expected, atol=1e-13)
        v = np.array([0.3, -1.2, 2.0])
        D = rk.dcm_rows(tuple(q1))
        np.testing.assert_allclose(rk.mat_vec(D, tuple(v)), frames.dcm(q1) @ v, atol=1e-13)
        np.testing.assert_allclose(rk.mat_t_vec(D, tuple(v)), frames.dcm(q1).T @ v, atol=1e-13)


def test_quat_rate_follows_the_dcm_kinematics_and_canonical_the_sign():
    from scipy.linalg import expm

    rng = np.random.default_rng(7)
    dt = 1e-6
    for q in _random_quats(20, 8):
        w = rng.normal(size=3)
        stepped = q + dt * np.array(rk.quat_rate(tuple(q), tuple(w)))
        # dD_AB/dt = -[w x] D_AB (docs/conventions.md), to first order in dt
        want = expm(-frames.skew(w) * dt) @ Rotation.from_quat(q).as_matrix()
        np.testing.assert_allclose(Rotation.from_quat(stepped).as_matrix(), want, atol=1e-11)
        c = np.array(rk.canonical(tuple(-2.0 * q)))
        assert abs(np.linalg.norm(c) - 1.0) < 1e-15 and c[3] >= 0
        np.testing.assert_allclose(Rotation.from_quat(c).as_matrix(), Rotation.from_quat(q).as_matrix(), atol=1e-14)
