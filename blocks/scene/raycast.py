"""First-hit ray queries on a triangle mesh with embree (embreex), no trimesh.

The same arithmetic as trimesh's ``ray_pyembree.RayMeshIntersector``
(vertices moved to the bounding-box corner and scaled to a ~100 m box for
float32 precision, directions unitized in float32) so the triangle hit by
each ray is the same as before trimesh was dropped from the start-up path
(issue 13; ``tests/blocks/scene/test_mesh.py`` compares the two).
"""

from __future__ import annotations

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh as EmbreeMesh

from rpo.blocks.scene.mesh import TriangleMesh


class FirstHit:
    """Index of the first triangle each ray hits, the embree scene built once.

    Parameters
    ----------
    mesh : TriangleMesh
        The surface [m].
    """

    def __init__(self, mesh: TriangleMesh):
        vertices = np.array(mesh.vertices, dtype=np.float64)
        self._origin = vertices.min(axis=0)
        self._scale = float(100.0 / mesh.scale)  # trimesh's scale_to_box
        self._scene = rtcore_scene.EmbreeScene()
        EmbreeMesh(scene=self._scene, vertices=((vertices - self._origin) * self._scale).astype(np.float32),
                   indices=mesh.faces.astype(np.int32))

    def intersects_first(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """First triangle hit by each ray.

        Parameters
        ----------
        origins : (n, 3) ndarray
            Ray origins [m].
        directions : (n, 3) ndarray
            Ray directions (any length > 0).

        Returns
        -------
        (n,) int ndarray
            Face index, -1 where the ray hits nothing.
        """
        origins = np.array(origins, dtype=np.float32)
        directions = np.array(directions, dtype=np.float32)
        # trimesh's util.unitize on the float32 copy: norm in float64, then the product
        norm = np.sqrt(np.dot(directions * directions, [1.0, 1.0, 1.0]))
        valid = norm > 1e-13  # trimesh's TOL_ZERO
        norm[valid] **= -1
        directions = directions * norm.reshape((-1, 1))
        scaled = (np.array(origins, dtype=np.float64) - self._origin) * self._scale
        return self._scene.run(scaled.astype(np.float32), directions.astype(np.float32))
