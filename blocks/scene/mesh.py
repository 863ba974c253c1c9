"""A small triangle mesh in numpy: what the target model needs, without trimesh.

Importing trimesh costs about 1.4 s (it pulls in networkx, scipy.optimize and
more), which was most of the co-simulation's start-up (issue 13). The default
target is a few boxes, so it is built here with the same arithmetic trimesh
uses (``creation.box``, ``apply_transform``, ``util.concatenate``,
``triangles.cross``/``area``): the vertices, face normals and areas are the
same bits, so the sampled model points and the rendered images are unchanged
(``tests/blocks/scene/test_mesh.py`` compares them with trimesh). trimesh is
imported only to read a mesh file or when asked for (:meth:`to_trimesh`).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

# trimesh's unit box (trimesh/resources/templates/box.json): the vertex and face
# order decides which face a sample lands on, so it is copied exactly
_BOX_VERTICES = np.array([[0, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 1],
                          [1, 0, 0], [1, 0, 1], [1, 1, 0], [1, 1, 1]], dtype=np.float64)
_BOX_FACES = np.array([[1, 3, 0], [4, 1, 0], [0, 3, 2], [2, 4, 0], [1, 7, 3], [5, 1, 4],
                       [5, 7, 1], [3, 7, 2], [6, 4, 2], [2, 7, 6], [6, 5, 4], [7, 5, 6]], dtype=np.int64)
_BOX_NORMALS = np.array([[-1, 0, 0], [0, -1, 0], [-1, 0, 0], [0, 0, -1], [0, 0, 1], [0, -1, 0],
                         [0, 0, 1], [0, 1, 0], [0, 0, -1], [0, 1, 0], [1, 0, 0], [1, 0, 0]], dtype=np.float64)


class TriangleMesh:
    """Triangles in one frame [m]: vertices, faces and unit face normals.

    Parameters
    ----------
    vertices : (n, 3) float ndarray
        Vertex positions [m].
    faces : (m, 3) int ndarray
        Vertex indices of each triangle (counter-clockwise seen from outside).
    face_normals : (m, 3) float ndarray
        Outward unit normal of each face.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, face_normals: np.ndarray):
        self.vertices = np.array(vertices, dtype=np.float64)
        self.faces = np.array(faces, dtype=np.int64)
        self.face_normals = np.array(face_normals, dtype=np.float64)

    def copy(self) -> TriangleMesh:
        """An independent copy."""
        return TriangleMesh(self.vertices, self.faces, self.face_normals)

    @cached_property
    def triangles(self) -> np.ndarray:
        """(m, 3, 3) vertex positions of each face [m]."""
        return self.vertices[self.faces]

    @cached_property
    def triangles_cross(self) -> np.ndarray:
        """(m, 3) cross product of two edges of each face (trimesh's ``triangles.cross``)."""
        tri = self.triangles
        vectors = tri[:, 1:, :] - tri[:, :2, :]
        return np.cross(vectors[:, 0], vectors[:, 1])

    @cached_property
    def area_faces(self) -> np.ndarray:
        """(m,) area of each face [m^2]."""
        return np.sqrt((self.triangles_cross ** 2).sum(axis=1)) / 2.0

    @cached_property
    def triangles_center(self) -> np.ndarray:
        """(m, 3) centroid of each face [m]."""
        return self.triangles.mean(axis=1)

    @property
    def extents(self) -> np.ndarray:
        """(3,) edge lengths of the axis-aligned bounding box of the used vertices [m]."""
        used = self.vertices[np.unique(self.faces)]
        return np.ptp(np.array([used.min(axis=0), used.max(axis=0)]), axis=0)

    @property
    def scale(self) -> float:
        """Diagonal of the bounding box [m] (trimesh's ``scale``: 1.0 when degenerate)."""
        scale = float((self.extents ** 2).sum() ** 0.5)
        return scale if scale >= 1e-12 else 1.0

    def to_trimesh(self) -> Any:
        """The same mesh as a ``trimesh.Trimesh`` (imports trimesh)."""
        import trimesh  # noqa: PLC0415 - 1.4 s of import, only for who asks

        return trimesh.Trimesh(vertices=self.vertices, faces=self.faces, face_normals=self.face_normals,
                               process=False)


def _unitize(vectors: np.ndarray) -> np.ndarray:
    # trimesh's util.unitize(threshold=0): reciprocal of the norm, then a product
    norm = np.sqrt(np.dot(vectors * vectors, [1.0] * vectors.shape[1]))
    valid = norm > 0
    norm[valid] **= -1
    return vectors * norm.reshape((-1, 1))


def box_mesh(extents: Any, transform: np.ndarray | None = None) -> TriangleMesh:
    """A box centred at the origin, then moved by a rigid transform.

    Parameters
    ----------
    extents : (3,) float
        Edge lengths [m].
    transform : (4, 4) ndarray, optional
        Homogeneous rigid transform applied to the box (rotation and
        translation; no reflection).

    Returns
    -------
    TriangleMesh
        12 triangles, in trimesh's ``creation.box`` order.
    """
    vertices = _BOX_VERTICES.copy()
    vertices -= 0.5
    vertices *= np.asarray(extents, dtype=np.float64)
    normals = _BOX_NORMALS.copy()
    if transform is None or np.abs(transform - np.eye(4)).max() < 1e-8:
        return TriangleMesh(vertices, _BOX_FACES, normals)
    matrix = np.asarray(transform, dtype=np.float64)
    # trimesh's transform_points and apply_transform: same products, same bits
    stack = np.column_stack((vertices, np.ones(len(vertices))))
    vertices = np.dot(matrix, stack.T).T[:, :3]
    linear = matrix[:3, :3]
    if np.abs(linear - np.eye(3)).max() >= 1e-6:  # trimesh's has_rotation
        adjugate = np.cross(linear.T[[1, 2, 0]], linear.T[[2, 0, 1]])
        normals = _unitize(np.dot(normals, adjugate))
    return TriangleMesh(vertices, _BOX_FACES, normals)


def concatenate(meshes: list[TriangleMesh]) -> TriangleMesh:
    """One mesh of several, faces kept in order, indices offset."""
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return TriangleMesh(np.vstack([m.vertices for m in meshes]),
                        np.vstack([m.faces + k for m, k in zip(meshes, offsets)]),
                        np.vstack([m.face_normals for m in meshes]))


def as_triangle_mesh(mesh: Any) -> TriangleMesh:
    """A :class:`TriangleMesh` of a TriangleMesh or a ``trimesh.Trimesh`` (copied)."""
    if isinstance(mesh, TriangleMesh):
        return mesh.copy()
    return TriangleMesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(mesh.face_normals))


def with_cross_normals(mesh: TriangleMesh) -> TriangleMesh:
    """The mesh with face normals recomputed from the edges' cross products.

    What ``trimesh.Trimesh.copy()`` did to every target model (the copy drops
    the cached normals): the unit cross product, zero for a face of area
    ~0. It differs from a box's rotated normals in the last bits, which the
    estimator's model normals, and so the closed loop, would see.
    """
    crosses = mesh.triangles_cross
    norm = np.sqrt(np.dot(crosses * crosses, [1.0, 1.0, 1.0]))
    valid = norm > 1e-13  # trimesh's TOL_ZERO
    norm[valid] **= -1
    normals = np.zeros_like(crosses)
    normals[valid] = (crosses * norm.reshape((-1, 1)))[valid]
    return TriangleMesh(mesh.vertices, mesh.faces, normals)
