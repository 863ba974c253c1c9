"""Surface sampling: points on the faces, area-uniform, seeded, with face normals."""

import numpy as np
import pytest
import trimesh

from rpo.blocks.errors import ParameterError
from rpo.blocks.scene import default_target
from rpo.blocks.scene.sampling import sample_surface

BOX = (1.0, 2.0, 3.0)  # [m]


def test_points_on_box_faces_with_outward_normals():
    box = trimesh.creation.box(extents=BOX)
    p, n = sample_surface(box, 2000, seed=1)
    assert p.shape == n.shape == (2000, 3)
    half = 0.5 * np.asarray(BOX)
    # each point on exactly the face its normal names: |x_k| = half_k along the normal's axis, inside elsewhere
    axis = np.argmax(np.abs(n), axis=1)
    np.testing.assert_allclose(np.abs(n[np.arange(2000), axis]), 1.0)
    np.testing.assert_allclose(p[np.arange(2000), axis], n[np.arange(2000), axis] * half[axis], atol=1e-12)
    assert np.all(np.abs(p) <= half + 1e-12)


def test_area_uniform_share_per_face_pair():
    box = trimesh.creation.box(extents=BOX)
    n_pts = 20000
    _, n = sample_surface(box, n_pts, seed=2)
    counts = np.bincount(np.argmax(np.abs(n), axis=1), minlength=3)
    a, b, c = BOX
    area = np.array([b * c, a * c, a * b])  # faces normal to x, y, z
    expected = n_pts * area / area.sum()
    # binomial standard deviation sqrt(N p (1-p)) <= 71 points here: 5 sigma
    np.testing.assert_allclose(counts, expected, atol=5 * np.sqrt(n_pts * 0.25))


def test_seeded_and_same_as_target_model():
    t = default_target()
    p1, n1 = sample_surface(t.mesh, 300, seed=7)
    p2, n2 = t.sample_points(300, seed=7)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(n1, n2)
    p3, _ = sample_surface(t.mesh, 300, seed=8)
    assert not np.array_equal(p1, p3)


@pytest.mark.parametrize("n", [0, -5, 2.5])
def test_bad_count_raises(n):
    with pytest.raises(ParameterError, match="n must be"):
        sample_surface(trimesh.creation.box(extents=BOX), n)
