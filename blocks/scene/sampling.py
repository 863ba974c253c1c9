"""Point sampling of a target surface, shared by the estimator's model points.

One function, so the points the estimator matches against (front surface,
ICP) are drawn the same way whether it is handed a :class:`TargetModel` or a
bare mesh.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rpo.blocks.errors import ParameterError


def sample_surface(mesh: Any, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform random points on a triangle mesh, with their face normals.

    Parameters
    ----------
    mesh : TriangleMesh or trimesh.Trimesh
        The surface, in {T} [m] (``vertices``, ``faces``, ``face_normals``
        and ``area_faces`` are read).
    n : int
        Number of points, >= 1.
    seed : int
        Seed of the sampling (deterministic: same seed, same points).

    Returns
    -------
    points_T : (n, 3) ndarray
        Points in {T} [m].
    normals_T : (n, 3) ndarray
        Outward unit normal of the face each point lies on, in {T}.

    Raises
    ------
    ParameterError
        ``n`` is not a positive integer.
    """
    if int(n) != n or n < 1:
        raise ParameterError(f"sample_surface: n must be an integer >= 1, got {n!r}")
    # trimesh.sample.sample_surface's draws and arithmetic, step for step, so the
    # points are the same bits without importing trimesh (1.4 s, issue 13)
    vertices, faces = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces)
    weight_cum = np.cumsum(np.asarray(mesh.area_faces, dtype=np.float64))
    random = np.random.default_rng(seed).random
    face_index = np.searchsorted(weight_cum, random(int(n)) * weight_cum[-1])
    tri_origins = vertices[faces[:, 0]]
    tri_vectors = vertices[faces[:, 1:]].copy()
    tri_vectors -= np.tile(tri_origins, (1, 2)).reshape((-1, 2, 3))
    tri_origins, tri_vectors = tri_origins[face_index], tri_vectors[face_index]
    lengths = random((len(tri_vectors), 2, 1))
    lengths[lengths.sum(axis=1).reshape(-1) > 1.0] -= 1.0  # fold the far half of the parallelogram back
    points = (tri_vectors * np.abs(lengths)).sum(axis=1) + tri_origins
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face_index]
    return points, normals
