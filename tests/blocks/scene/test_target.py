"""Target model: dimensions, sampling, mesh loading and its errors."""

import numpy as np
import pytest
import trimesh

from rpo.blocks.errors import ParameterError
from rpo.blocks.scene.target import MeshFileError, default_target, load_target, target_from_spec


def test_default_target_dimensions():
    t = default_target()
    bus = t.mesh.vertices[t.faces[t.part_faces["bus"]].ravel()]
    np.testing.assert_allclose(bus.max(axis=0) - bus.min(axis=0), [3.0, 2.5, 2.0])
    np.testing.assert_allclose(t.part_centre("bus"), 0.0, atol=1e-12)
    for part, dims in (("paddle", (2.0, 4.0)), ("antenna", (3.2, 1.5))):
        idx = t.part_faces[part]
        area = t.mesh.area_faces[idx].sum()
        a, b = dims
        thick = 0.05 if part == "paddle" else 0.1
        assert area == pytest.approx(2 * (a * b + a * thick + b * thick))
    assert all(len(f) == 12 for f in t.part_faces.values())  # closed boxes, one after another
    assert t.mesh.to_trimesh().is_volume  # every box closed and wound outward


def test_sample_points_on_surface_with_normals_and_seeded():
    t = default_target()
    p, n = t.sample_points(500, seed=3)
    p2, _ = t.sample_points(500, seed=3)
    np.testing.assert_array_equal(p, p2)
    assert p.shape == n.shape == (500, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    # each point lies inside some triangle whose normal is the returned normal
    tri = t.mesh.triangles  # (F, 3, 3)
    on = np.zeros(len(p), bool)
    for f in range(len(tri)):
        a, b, c = tri[f]
        same_n = np.linalg.norm(n - t.face_normals[f], axis=1) < 1e-9
        plane = np.abs((p - a) @ t.face_normals[f]) < 1e-9
        bary = np.linalg.lstsq(np.column_stack([b - a, c - a]), (p - a).T, rcond=None)[0]
        inside = (bary[0] >= -1e-9) & (bary[1] >= -1e-9) & (bary.sum(axis=0) <= 1 + 1e-9)
        on |= same_n & plane & inside
    assert on.all()


def test_load_mesh_file_with_scale(tmp_path):
    box = trimesh.creation.box(extents=(1000.0, 2000.0, 500.0))
    path = tmp_path / "box_mm.stl"
    box.export(path)
    t = load_target(path, scale=1e-3)
    np.testing.assert_allclose(t.mesh.extents, [1.0, 2.0, 0.5])
    np.testing.assert_allclose(target_from_spec(str(path), 1e-3).mesh.extents, [1.0, 2.0, 0.5])


def test_mesh_errors(tmp_path):
    with pytest.raises(MeshFileError, match="not found"):
        load_target(tmp_path / "missing.obj")
    bad = tmp_path / "junk.stl"
    bad.write_text("this is not a mesh")
    with pytest.raises(MeshFileError, match="junk.stl"):
        load_target(bad)
    with pytest.raises(ParameterError):
        load_target(bad, scale=0.0)
