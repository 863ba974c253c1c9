"""The scalar quaternion kernels agree with blocks.frames (scipy Rotation)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from blocks import frames
from blocks import rotation_kernels as rk


def _random_quats(n, seed):
    qs = Rotation.random(n, random_state=seed).as_quat()
    # include the awkward cases: identity, 180 deg turns about each axis, w < 0
    extra = np.array([[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                      [0.6, 0.8, 0, 1e-9], [0.1, 0.2, 0.3, -0.9]], dtype=float)
    extra /= np.linalg.norm(extra, axis=1, keepdims=True)
    return np.vstack([qs, extra])


@pytest.mark.parametrize("q", _random_quats(40, 3))
def test_dcm_rows_matches_frames(q):
    np.testing.assert_allclose(np.reshape(rk.dcm_rows(tuple(q)), (3, 3)), frames.dcm(q), atol=1e-14)


@pytest.mark.parametrize("q", _random_quats(40, 4))
def test_quat_from_rows_round_trip(q):
    got = rk.quat_from_rows(tuple(frames.dcm(q).reshape(-1)))
    assert got[3] >= 0.0
    np.testing.assert_allclose(got, frames.quat(frames.dcm(q)), atol=1e-12)
    assert frames.angle_between(np.array(got), q) < 1e-12


def test_compose_inv_and_matvec_match_frames():
    qa, qb = _random_quats(30, 5), _random_quats(30, 6)
    for q1, q2 in zip(qa, qb):
        expected = frames.compose(q1, frames.inverse(q2))
        got = np.array(rk.compose_inv(tuple(q1), tuple(q2)))
        np.testing.assert_allclose(got, expected, atol=1e-13)
        v = np.array([0.3, -1.2, 2.0])
        D = rk.dcm_rows(tuple(q1))
        np.testing.assert_allclose(rk.mat_vec(D, tuple(v)), frames.dcm(q1) @ v, atol=1e-13)
        np.testing.assert_allclose(rk.mat_t_vec(D, tuple(v)), frames.dcm(q1).T @ v, atol=1e-13)


def test_quat_rate_and_canonical_match_frames():
    rng = np.random.default_rng(7)
    for q in _random_quats(20, 8):
        w = rng.normal(size=3)
        np.testing.assert_allclose(rk.quat_rate(tuple(q), tuple(w)), frames.quat_rate(q, w), atol=1e-15)
        np.testing.assert_allclose(rk.canonical(tuple(-2.0 * q)), frames.canonical(-2.0 * q), atol=1e-15)
