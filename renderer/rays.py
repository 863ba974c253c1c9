"""Geometry by embree ray casting (embreex), the alternative back end.

Primary rays only inside the target's projected bounding box, shadow rays
toward the sun from every hit. Produces the same G-buffer as
:class:`rpo.renderer.raster.RasterBackend`; kept for the comparison in
``docs/renderer.md`` and as an independent reference in the tests.
"""

from __future__ import annotations

import numpy as np
from embreex import mesh_construction, rtcore_scene

from rpo.blocks.scene.rig import StereoRig
from rpo.blocks.scene.target import TargetModel
from rpo.renderer.lighting import Lighting

_EPS = 1e-3  # shadow-ray origin offset along the normal [m]


class RayBackend:
    """Ray-cast G-buffers of one target seen by one rig (same API as ``RasterBackend``)."""

    def __init__(self, target: TargetModel, rig: StereoRig, lighting: Lighting):
        self.target, self.rig = target, rig
        self.scene = rtcore_scene.EmbreeScene()
        self._mesh = mesh_construction.TriangleMesh(self.scene, target.mesh.triangles.astype(np.float32))
        H, W = rig.height, rig.width
        self._cols, self._rows = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))

    def prepare(self, sun_T: np.ndarray) -> None:
        """Remember the sun direction ``sun_T`` (3,) in {T}."""
        self.sun_T = np.asarray(sun_T, dtype=float)

    def _bbox(self, R_camT, t_cam):
        rig = self.rig
        p = self.target.vertices @ R_camT.T + t_cam
        if np.all(p[:, 2] <= 0):
            return None
        if np.any(p[:, 2] <= 0):  # straddles the camera plane: cast the whole frame
            return 0, rig.height - 1, 0, rig.width - 1
        u, v = rig.fx * p[:, 0] / p[:, 2] + rig.cx, rig.fy * p[:, 1] / p[:, 2] + rig.cy
        c0, c1 = max(0, int(np.floor(u.min()))), min(rig.width - 1, int(np.ceil(u.max())))
        r0, r1 = max(0, int(np.floor(v.min()))), min(rig.height - 1, int(np.ceil(v.max())))
        return (r0, r1, c0, c1) if r0 <= r1 and c0 <= c1 else None

    def view(self, R_camT: np.ndarray, t_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """G-buffer of one camera with ``p_cam = R_camT p_T + t_cam`` (see ``RasterBackend.view``)."""
        rig = self.rig
        H, W = rig.height, rig.width
        depth = np.full((H, W), np.inf)
        fbuf = np.full((H, W), -1, np.int32)
        lit = np.zeros((H, W), np.float32)
        box = self._bbox(R_camT, t_cam)
        if box is None:
            return depth, fbuf, lit
        r0, r1, c0, c1 = box
        cols, rows = self._cols[r0:r1 + 1, c0:c1 + 1].ravel(), self._rows[r0:r1 + 1, c0:c1 + 1].ravel()
        # ray direction with unit z in the camera: embree's t is then the depth itself
        d_cam = np.column_stack([(cols - rig.cx) / rig.fx, (rows - rig.cy) / rig.fy, np.ones_like(cols)])
        d_T = d_cam @ R_camT
        o_T = -R_camT.T @ t_cam
        org = np.broadcast_to(o_T, d_T.shape).astype(np.float32)
        hit = self.scene.run(org, d_T.astype(np.float32), output=1)
        prim, t = hit["primID"], hit["tfar"].astype(np.float64)
        ok = prim >= 0
        rr, cc = rows[ok].astype(int), cols[ok].astype(int)
        depth[rr, cc] = t[ok]
        fbuf[rr, cc] = prim[ok]
        n = self.target.face_normals[prim[ok]]
        n = np.where(((n * d_T[ok]).sum(axis=1) > 0)[:, None], -n, n)  # face the camera
        p = o_T + t[ok, None] * d_T[ok] + _EPS * n
        sun = np.broadcast_to(self.sun_T, p.shape).astype(np.float32)
        occluded = self.scene.run(p.astype(np.float32), sun, query="OCCLUDED")
        lit[rr, cc] = (occluded < 0).astype(np.float32)
        return depth, fbuf, lit
