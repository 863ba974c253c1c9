"""The one quaternion convention (blocks/frames.py) against scipy's Rotation, the reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from rpo.blocks.frames import angle_between, angles_between, canonical, compose, dcm, inverse, quat, quat_rate, skew

quaternions = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1)


@settings(max_examples=60, deadline=None)
@given(quaternions)
def test_dcm_is_scipys_matrix(q):
    np.testing.assert_allclose(dcm(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(quaternions, quaternions)
def test_compose_multiplies_the_matrices(q1, q2):
    q12 = compose(q1, q2)
    np.testing.assert_allclose(dcm(q12), dcm(q1) @ dcm(q2), atol=1e-12)
    assert q12[3] >= 0 and abs(np.linalg.norm(q12) - 1) < 1e-12


@settings(max_examples=40, deadline=None)
@given(quaternions)
def test_inverse_quat_and_canonical(q):
    np.testing.assert_allclose(dcm(inverse(q)), dcm(q).T, atol=1e-12)
    assert angle_between(quat(dcm(q)), q) < 1e-7 and quat(dcm(q))[3] >= 0
    assert angle_between(q, -np.asarray(q)) < 1e-7  # q and -q are the same attitude


def test_quat_rate_matches_the_dcm_kinematics():
    rng = np.random.default_rng(3)
    q, w, dt = canonical(rng.normal(size=4)), rng.normal(size=3), 1e-6
    # dD_AB/dt = -[w x] D_AB (docs/conventions.md)
    np.testing.assert_allclose(dcm(q + dt * quat_rate(q, w)), expm(-skew(w) * dt) @ dcm(q), atol=1e-11)


def test_a_vector_maps_from_B_to_A():
    # q_AB for a +90 deg turn of {A} about z relative to {B}: x_B is -y in {A}
    q_AB = Rotation.from_euler("z", -90, degrees=True).as_quat()
    np.testing.assert_allclose(dcm(q_AB) @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], atol=1e-12)


def test_angles_between_is_angle_between_row_by_row_and_nan_for_unset_quaternions():
    rng = np.random.default_rng(5)
    q1, q2 = Rotation.random(50, random_state=rng).as_quat(), Rotation.random(50, random_state=rng).as_quat()
    q1[7] = 0.0  # an estimate not yet set
    got = angles_between(q1, q2)
    assert np.isnan(got[7]) and np.isnan(got).sum() == 1
    want = [angle_between(a, b) for k, (a, b) in enumerate(zip(q1, q2)) if k != 7]
    np.testing.assert_allclose(np.delete(got, 7), want, rtol=0, atol=1e-12)
    assert angles_between(q2[:1], -q2[:1])[0] < 1e-7  # q and -q: the same attitude
