"""The numpy target mesh, sampling and ray query against trimesh, bit for bit."""

import numpy as np
import pytest
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from rpo.blocks.scene.mesh import TriangleMesh, as_triangle_mesh, box_mesh, concatenate, with_cross_normals
from rpo.blocks.scene.raycast import FirstHit
from rpo.blocks.scene.sampling import sample_surface
from rpo.blocks.scene.target import DEFAULT_PARTS, _box_transform, default_target

ATTRS = ("vertices", "faces", "face_normals", "triangles", "area_faces", "triangles_center", "extents")


def _trimesh_default():
    """The default target as trimesh built it before issue 13 (TargetModel kept a copy)."""
    boxes = [trimesh.creation.box(extents=p.size, transform=_box_transform(p)) for p in DEFAULT_PARTS]
    return trimesh.util.concatenate(boxes).copy()


def test_default_target_same_bits_as_trimesh():
    ours, ref = default_target().mesh, _trimesh_default()
    for name in ATTRS:
        np.testing.assert_array_equal(getattr(ours, name), np.asarray(getattr(ref, name)), err_msg=name)
    assert ours.scale == ref.scale


@pytest.mark.parametrize("rotvec", [(0.0, 0.0, 0.0), (0.3, -1.2, 2.0), (np.pi, 0.0, 0.0)])
def test_box_same_bits_as_trimesh(rotvec):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = (0.4, -2.0, 7.5)
    ours, ref = box_mesh((1.5, 0.2, 3.0), T), trimesh.creation.box(extents=(1.5, 0.2, 3.0), transform=T)
    for name in ATTRS:
        np.testing.assert_array_equal(getattr(ours, name), np.asarray(getattr(ref, name)), err_msg=name)


def test_sampling_same_bits_as_trimesh():
    mesh = default_target().mesh
    points, normals = sample_surface(mesh, 2000, seed=11)
    ref, face = trimesh.sample.sample_surface(_trimesh_default(), 2000, seed=11)
    np.testing.assert_array_equal(points, ref)
    np.testing.assert_array_equal(normals, mesh.face_normals[face])


def test_first_hit_same_triangles_as_trimesh():
    mesh = default_target().mesh
    rng = np.random.default_rng(5)
    origins = rng.normal(0.0, 1.0, (3000, 3)) * [2.0, 2.0, 2.0] + [0.0, 15.0, 0.0]
    targets = rng.uniform(-3.0, 3.0, (3000, 3))
    d = targets - origins
    d /= np.linalg.norm(d, axis=1)[:, None]
    ours = FirstHit(mesh).intersects_first(origins, d)
    ref = RayMeshIntersector(_trimesh_default()).intersects_first(origins, d)
    np.testing.assert_array_equal(ours, ref)
    assert 0.3 < np.mean(ours >= 0) < 1.0  # some rays hit, some miss


def test_cross_normals_unit_outward_and_zero_for_a_degenerate_face():
    box = box_mesh((1.0, 2.0, 3.0))
    n = with_cross_normals(box).face_normals
    np.testing.assert_allclose(n, box.face_normals, atol=1e-15)  # the box's own normals, to round-off
    flat = TriangleMesh(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]]), [[0, 1, 2], [0, 1, 3]],
                        np.zeros((2, 3)))
    np.testing.assert_array_equal(with_cross_normals(flat).face_normals, [[0.0, 0, 0], [0, 0, 1]])


def test_concatenate_offsets_faces_and_copy_is_independent():
    a, b = box_mesh((1.0, 1.0, 1.0)), box_mesh((2.0, 2.0, 2.0))
    both = concatenate([a, b])
    assert both.faces.min() == 0 and both.faces.max() == 15
    np.testing.assert_array_equal(both.triangles[12:], b.triangles)
    c = as_triangle_mesh(both)
    c.vertices[:] = 0.0
    assert both.vertices.any()
    assert isinstance(as_triangle_mesh(trimesh.creation.box()), TriangleMesh)
    np.testing.assert_allclose(both.area_faces.sum(), 6.0 + 24.0)  # two cubes' surfaces
