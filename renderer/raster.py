"""Geometry by numba z-buffer rasterisation, shadows by a shadow map.

The chosen back end (``docs/renderer.md``: ~2x faster than embree rays here).
Produces the per-view G-buffer the shader consumes: depth [m] along the
optical axis, face index, sun visibility.
"""

from __future__ import annotations

import os

import numpy as np

from rpo.blocks.scene.rig import StereoRig
from rpo.blocks.scene.target import TargetModel
from rpo.renderer._jit import kernels
from rpo.renderer.lighting import Lighting, light_axes

#: Triangles with a vertex closer than this to a camera plane are not drawn [m]
#: (no near-plane clipping: the chaser never gets that close to the target).
Z_NEAR = 0.05


def _bands() -> int:
    return max(4, 4 * (os.cpu_count() or 1))


class RasterBackend:
    """Rasterised G-buffers of one target seen by one rig.

    Parameters
    ----------
    target : TargetModel
    rig : StereoRig
    lighting : Lighting
    """

    def __init__(self, target: TargetModel, rig: StereoRig, lighting: Lighting):
        self.k = kernels()
        self.target, self.rig, self.lighting = target, rig, lighting
        H, W = rig.height, rig.width
        self._q = np.empty((H, W))
        self._f = np.empty((H, W), np.int32)
        n = lighting.shadow_map
        self._smap = np.empty((n, n), np.float32)  # float32: half the memory traffic, 1 mm resolution is plenty
        self._sfid = np.empty((n, n), np.int32)
        self._all = np.ones(len(target.faces), bool)
        self._intr = np.array([rig.fx, rig.fy, rig.cx, rig.cy])

    def prepare(self, sun_T: np.ndarray) -> None:
        """Render the shadow map for the sun direction ``sun_T`` (3,) in {T}."""
        self.L_T = light_axes(sun_T)
        rad = 1.01 * self.target.radius
        n = self.lighting.shadow_map
        tpm = n / (2.0 * rad)
        p = self.target.vertices @ self.L_T.T
        sx, sy = (p[:, 0] + rad) * tpm - 0.5, (p[:, 1] + rad) * tpm - 0.5
        self.k.rasterise(sx, sy, p[:, 2], self._all, self.target.faces, self._smap, self._sfid, _bands())
        self._s_par = np.array([rad, tpm, self.lighting.shadow_bias])

    def view(self, R_camT: np.ndarray, t_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """G-buffer of one camera with ``p_cam = R_camT p_T + t_cam``.

        Returns
        -------
        depth : (H, W) float64
            Depth along the optical axis [m], ``inf`` on the background.
        fbuf : (H, W) int32
            Face index, -1 on the background.
        lit : (H, W) float32
            Sun visibility in [0, 1].
        """
        rig = self.rig
        p = self.target.vertices @ R_camT.T + t_cam
        z = p[:, 2]
        zs = np.where(z > Z_NEAR, z, 1.0)
        sx, sy = rig.fx * p[:, 0] / zs + rig.cx, rig.fy * p[:, 1] / zs + rig.cy
        ok = (z > Z_NEAR)[self.target.faces].all(axis=1)
        self.k.rasterise(sx, sy, 1.0 / zs, ok, self.target.faces, self._q, self._f, _bands())
        fbuf = self._f.copy()
        with np.errstate(divide="ignore"):
            depth = np.where(fbuf >= 0, 1.0 / self._q, np.inf)
        lit = np.empty(depth.shape, np.float32)
        R_Tcam = np.ascontiguousarray(R_camT.T)
        o_T = -R_Tcam @ t_cam
        self.k.shadow_lookup(depth, fbuf, R_Tcam, o_T, self._intr, self._smap, self.L_T, self._s_par, lit)
        return depth, fbuf, lit
