"""Point sampling of a target surface, shared by the estimator's model points.

One function, so the points the estimator matches against (front surface,
ICP) are drawn the same way whether it is handed a :class:`TargetModel` or a
bare mesh.
"""

from __future__ import annotations

import numpy as np
import trimesh

from rpo.blocks.errors import ParameterError


def sample_surface(mesh: trimesh.Trimesh, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform random points on a triangle mesh, with their face normals.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The surface, in {T} [m].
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
    points, face_index = trimesh.sample.sample_surface(mesh, int(n), seed=seed)
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face_index]
    return np.asarray(points, dtype=float), normals
