"""ICP's nearest-point search (issue 13): pykdtree and scipy give the same pairs and distances, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

import rpo.blocks.estimator.nearest as nearest
from rpo.blocks.estimator.icp import IcpConfig
from rpo.blocks.estimator.registration import register
from rpo.blocks.estimator.front_surface import FrontSurfaceModel
from rpo.blocks.scene import StereoRig, default_target

pytestmark = pytest.mark.skipif(nearest._PyKDTree is None, reason="pykdtree not installed: scipy is the only backend")


def _clouds(seed: int = 0):
    rng = np.random.default_rng(seed)
    model = rng.normal(size=(1000, 3))
    query = 1.5 * rng.normal(size=(1700, 3))
    query[:60] += 8.0  # far from every model point: beyond the bound
    return model, query


@pytest.mark.parametrize("upper", [np.inf, 2.0, 0.3])
def test_both_backends_give_the_same_indices_and_distances(upper, monkeypatch):
    model, query = _clouds()
    fast = nearest.NearestPoints(model)
    assert fast.backend == "pykdtree"
    d_fast, i_fast = fast.query(query, upper)
    monkeypatch.setattr(nearest, "BACKEND", "scipy")
    d_ref, i_ref = nearest.NearestPoints(model).query(query, upper)
    np.testing.assert_array_equal(d_fast, d_ref)  # the same doubles, not just close ones
    np.testing.assert_array_equal(i_fast, i_ref)
    assert i_fast.dtype == np.intp
    if np.isfinite(upper):  # beyond the bound: inf and the index one past the model, as scipy says
        missed = ~np.isfinite(d_fast)
        assert missed[:60].all() and np.all(i_fast[missed] == len(model))


def test_distances_are_those_of_the_nearest_model_point():
    model, query = _clouds(1)
    d, idx = nearest.NearestPoints(model).query(query)
    brute = np.linalg.norm(query[:, None, :] - model[None, :, :], axis=2)  # independent: every pair
    np.testing.assert_array_equal(idx, brute.argmin(axis=1))
    np.testing.assert_allclose(d, brute.min(axis=1), rtol=1e-12)
    ref_d, _ = cKDTree(model).query(query)
    np.testing.assert_array_equal(d, ref_d)


def test_an_empty_query_gives_empty_arrays():
    d, idx = nearest.NearestPoints(np.eye(3)).query(np.zeros((0, 3)), 1.0)
    assert d.shape == (0,) and idx.shape == (0,) and idx.dtype == np.intp


def test_registration_is_the_same_on_either_backend(monkeypatch):
    """A whole two-pass ICP from 10 deg off: the same pose to the bit, whichever search pairs the points."""
    rig, target = StereoRig(), default_target()
    surface = FrontSurfaceModel(target)
    q_true, r_true = np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, -18.0, 0.0])
    front = surface.visible(q_true, r_true, rig, 1500, seed=3)
    rng = np.random.default_rng(5)
    P = front.points_T + r_true + rng.normal(0.0, 0.01, front.points_T.shape)  # {C} = {T} rotation
    rv = np.radians(10.0) * np.array([0.6, -0.8, 0.0])
    from scipy.spatial.transform import Rotation

    q0, r0 = Rotation.from_rotvec(rv).as_quat(), r_true + np.array([0.2, 0.3, -0.1])
    fast, _ = register(P, surface, rig, q0, r0, IcpConfig())
    monkeypatch.setattr(nearest, "BACKEND", "scipy")
    ref, _ = register(P, surface, rig, q0, r0, IcpConfig())
    assert fast.ok and ref.ok and fast.iterations == ref.iterations
    np.testing.assert_array_equal(fast.q_TC, ref.q_TC)
    np.testing.assert_array_equal(fast.r_CT_C, ref.r_CT_C)
    assert fast.residual == ref.residual
