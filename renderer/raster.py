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
from rpo.renderer._jit import kernels, raster_kernels
from rpo.renderer.lighting import Lighting, light_axes

#: Triangles with a vertex closer than this to a camera plane are not drawn [m]
#: (no near-plane clipping: the chaser never gets that close to the target).
Z_NEAR = 0.05


def _bands() -> int:
    return max(4, 4 * (os.cpu_count() or 1))


def _rect(sx: np.ndarray, sy: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Pixel rows and columns ``(r0, r1, c0, c1)``, half-open, holding the points ``(sx, sy)``.

    The rasteriser samples pixel ``[r, c]`` at ``(c, r)``: a face reaches only
    the pixels between its vertices' floor and ceil, clipped to the image.
    """
    H, W = shape
    if sx.size == 0:
        return np.zeros(4, np.int64)
    r0, r1 = int(np.clip(np.floor(sy.min()), 0, H)), int(np.clip(np.ceil(sy.max()) + 1, 0, H))
    c0, c1 = int(np.clip(np.floor(sx.min()), 0, W)), int(np.clip(np.ceil(sx.max()) + 1, 0, W))
    if r0 >= r1 or c0 >= c1:
        return np.zeros(4, np.int64)
    return np.array([r0, r1, c0, c1], np.int64)


class _ZBuffer:
    """A z-buffer that clears only where its previous frame drew."""

    def __init__(self, shape: tuple[int, int], shadow: bool) -> None:
        self.q = np.full(shape, -np.inf)
        self.f = np.full((1, 1) if shadow else shape, -1, np.int32)  # a shadow map needs no face indices
        self.shadow = shadow
        self._drawn = np.zeros(4, np.int64)  # rows r0:r1, columns c0:c1 drawn last (none yet)

    def draw(self, k, sx: np.ndarray, sy: np.ndarray, q: np.ndarray, ok: np.ndarray, faces: np.ndarray) -> None:
        """Rasterise the faces ``ok`` (see ``raster_kernels.rasterise``) into a cleared buffer."""
        used = faces[ok]
        rect = _rect(sx[used].ravel(), sy[used].ravel(), self.q.shape)
        k.rasterise(sx, sy, q, ok, faces, self.q, self.f, _bands(), self._drawn, rect[:2].copy(), self.shadow)
        self._drawn = rect


class RasterBackend:
    """Rasterised G-buffers of one target seen by one rig.

    Parameters
    ----------
    target : TargetModel
    rig : StereoRig
    lighting : Lighting
    """

    def __init__(self, target: TargetModel, rig: StereoRig, lighting: Lighting):
        self.k, self.rk = kernels(), raster_kernels()
        self.target, self.rig, self.lighting = target, rig, lighting
        self._view = _ZBuffer((rig.height, rig.width), shadow=False)
        n = lighting.shadow_map
        self._shadow = _ZBuffer((n, n), shadow=True)  # heights rounded to float32: 1 mm resolution is plenty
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
        # contiguous, as in view(): the same argument types compile the rasteriser once
        self._shadow.draw(self.rk, sx, sy, np.ascontiguousarray(p[:, 2]), self._all, self.target.faces)
        self._s_par = np.array([rad, tpm, self.lighting.shadow_bias])

    def _project(self, R_camT: np.ndarray, t_cam: np.ndarray):
        """Vertices in the camera ``p``, their safe depths, pixel coordinates, and the faces drawn."""
        rig = self.rig
        p = self.target.vertices @ R_camT.T + t_cam
        z = p[:, 2]
        zs = np.where(z > Z_NEAR, z, 1.0)
        sx, sy = rig.fx * p[:, 0] / zs + rig.cx, rig.fy * p[:, 1] / zs + rig.cy
        return p, zs, sx, sy, (z > Z_NEAR)[self.target.faces].all(axis=1)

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
        _, zs, sx, sy, ok = self._project(R_camT, t_cam)
        self._view.draw(self.rk, sx, sy, 1.0 / zs, ok, self.target.faces)
        shape = self._view.q.shape
        depth, fbuf, lit = np.empty(shape), np.empty(shape, np.int32), np.empty(shape, np.float32)
        R_Tcam = np.ascontiguousarray(R_camT.T)
        o_T = -R_Tcam @ t_cam
        self.k.gbuffer(self._view.q, self._view.f, R_Tcam, o_T, self._intr, self._shadow.q, self.L_T, self._s_par,
                       depth, fbuf, lit)
        return depth, fbuf, lit

    def view_area(self, R_camT: np.ndarray, t_cam: np.ndarray, s: int):
        """G-buffer of the target's pixels sampled ``s`` x ``s`` times each (the sensor integrates its pixels).

        Only the box of image pixels the target can touch is sampled: its cost follows
        the target's area in the image, which falls as 1 / range^2, not the image's.

        Returns
        -------
        rect : (4,) int64 ndarray
            Image rows ``r0:r1`` and columns ``c0:c1`` covered (all zero when the target
            is out of view).
        depth, fbuf, lit : (s (r1 - r0), s (c1 - c0)) ndarrays
            As :meth:`view`, at the sub-samples: image pixel ``[r, c]`` holds sub-samples
            ``[s (r - r0) + i, s (c - c0) + j]`` at ``(c - 1/2 + (j + 1/2) / s, r - 1/2 + (i + 1/2) / s)``.
        intr : (4,) ndarray
            ``(fx, fy, cx, cy)`` of the sub-sample grid, for the shader.
        """
        rig = self.rig
        p, zs, sx, sy, ok = self._project(R_camT, t_cam)
        used = self.target.faces[ok]
        # a face covers part of a pixel up to half a pixel beyond the centres it reaches
        rect = _rect(np.concatenate([sx[used].ravel() - 0.5, sx[used].ravel() + 0.5]),
                     np.concatenate([sy[used].ravel() - 0.5, sy[used].ravel() + 0.5]), (rig.height, rig.width))
        r0, r1, c0, c1 = (int(v) for v in rect)
        shape = (s * (r1 - r0), s * (c1 - c0))
        intr = np.array([s * rig.fx, s * rig.fy, s * (rig.cx - c0 + 0.5) - 0.5, s * (rig.cy - r0 + 0.5) - 0.5])
        buffer = _ZBuffer(shape, shadow=False)  # fresh: its size follows the target
        if shape[0] and shape[1]:
            buffer.draw(self.rk, intr[0] * p[:, 0] / zs + intr[2], intr[1] * p[:, 1] / zs + intr[3], 1.0 / zs, ok,
                        self.target.faces)
        depth, fbuf, lit = np.empty(shape), np.empty(shape, np.int32), np.empty(shape, np.float32)
        R_Tcam = np.ascontiguousarray(R_camT.T)
        if shape[0] and shape[1]:
            self.k.gbuffer(buffer.q, buffer.f, R_Tcam, -R_Tcam @ t_cam, intr, self._shadow.q, self.L_T, self._s_par,
                           depth, fbuf, lit)
        return rect, depth, fbuf, lit, intr
