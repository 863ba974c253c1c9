"""The stereo renderer: pose and sun in, two 8-bit images, depth and mask out.

Pipeline per frame: sun direction into {T}; per camera a G-buffer from the
geometry back end (``raster``: numba z-buffer + shadow map, the default;
``rays``: embree), then the shared numba MLI shader, the Sun's disk and glare when it is in or
near the field (:mod:`rpo.renderer.glare`) and the sensor model (fixed or
metered exposure, seeded read noise, 8-bit quantisation). With ``samples`` > 1
(by default beyond 25 m) each pixel's radiance is the mean of n x n sub-samples
of the target's box, as a sensor pixel integrates light (``docs/renderer.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rpo.blocks.errors import PortError
from rpo.blocks.frames import dcm
from rpo.blocks.scene.rig import D_KC, StereoRig
from rpo.blocks.scene.target import TargetModel, default_target
from rpo.renderer._jit import kernels
from rpo.renderer.glare import add_sun, pixel_rays
from rpo.renderer.lighting import Lighting, Sensor, metered_exposure, sun_in_T
from rpo.renderer.materials import TABLE
from rpo.renderer.texture import cached_bake

BACKENDS = ("raster", "rays")


@dataclass
class StereoFrame:
    """One rendered stereo pair.

    Attributes
    ----------
    left, right : (H, W) uint8 ndarray
        Grey images of the left and right cameras.
    depth : (H, W) float64 ndarray
        Ground-truth depth along the optical axis of the left camera [m],
        ``inf`` on the background.
    mask, mask_right : (H, W) bool ndarray
        Target pixels of the left / right image.
    in_fov : bool
        The target covers at least one pixel in both images.
    exposure : float
        Relative exposure both images were taken with.
    sun_in_fov : bool
        The Sun's direction lies in the left or right field of view.
    """

    left: np.ndarray
    right: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    mask_right: np.ndarray
    exposure: float = 0.9
    sun_in_fov: bool = False

    @property
    def in_fov(self) -> bool:
        return bool(self.mask.any() and self.mask_right.any())


def camera_pose(rig: StereoRig, r_CT_C: np.ndarray, q_TC: np.ndarray, cam: int) -> tuple[np.ndarray, np.ndarray]:
    """``(R_camT, t_cam)`` with ``p_cam = R_camT p_T + t_cam`` for camera ``cam``.

    ``cam`` 0 = left (at ``-b/2 x_K``), 1 = right. ``p_C = r_CT_C + D_CT p_T``,
    ``p_K = D_KC p_C``, ``p_cam = p_K - centre_K``.
    """
    centre_K = rig.left_centre_K if cam == 0 else rig.right_centre_K
    R = D_KC @ dcm(q_TC).T
    return R, D_KC @ np.asarray(r_CT_C, dtype=float) - centre_K


#: ``samples = 0`` (by range): sub-samples per pixel side beyond :data:`AREA_RANGE_M` [m] of range.
#: Point-sampled, the silhouette, the creases, the shadow edges and the fBm texture alias: the two
#: cameras see different jaggies, and the disparity error they cause grows with range (docs/renderer.md,
#: "Area-integrated pixels"). Within 25 m one sample keeps the proximity job's images (it flies
#: 17-20.6 m from the target) and its render budget as they are.
AREA_SAMPLES, AREA_RANGE_M = 3, 25.0


def samples_at(setting: int, r_CT_C: np.ndarray) -> int:
    """Sub-samples per pixel side for a picture of the target at ``r_CT_C`` [m] in {C}.

    ``setting`` when it is >= 1; 0 chooses by range: 1 up to :data:`AREA_RANGE_M`,
    :data:`AREA_SAMPLES` beyond.
    """
    if setting:
        return setting
    return AREA_SAMPLES if float(np.linalg.norm(r_CT_C)) > AREA_RANGE_M else 1


class Renderer:
    """CPU stereo renderer of a :class:`TargetModel`.

    Parameters
    ----------
    target : TargetModel, optional
        Default: :func:`rpo.blocks.scene.target.default_target`.
    rig : StereoRig
    sensor : Sensor
    lighting : Lighting
    backend : {"raster", "rays"}
    """

    def __init__(self, target: TargetModel | None = None, rig: StereoRig = StereoRig(),
                 sensor: Sensor = Sensor(), lighting: Lighting = Lighting(), backend: str = "raster",
                 samples: int = 1):
        if backend not in BACKENDS:
            raise ValueError(f"Renderer: backend must be one of {BACKENDS}, got {backend!r}")
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 0 <= samples <= 8:
            # 8 x 8 sub-samples are 64 shader calls a pixel; more buys nothing a pixel can show
            raise ValueError(f"Renderer: samples must be a whole number in 0..8 (0: by range), got {samples!r}")
        if backend != "raster" and samples != 1:
            raise ValueError(f"Renderer: samples={samples} needs the raster back end, not {backend!r}")
        self.samples = int(samples)
        self.target = target if target is not None else default_target()
        self.rig, self.sensor, self.lighting = rig, sensor, lighting
        self.k = kernels()
        if backend == "raster":
            from rpo.renderer.raster import RasterBackend
            self.backend = RasterBackend(self.target, rig, lighting)
        else:
            from rpo.renderer.rays import RayBackend
            self.backend = RayBackend(self.target, rig, lighting)
        self._intr = np.array([rig.fx, rig.fy, rig.cx, rig.cy])
        t = self.target
        baked = cached_bake(t.vertices, t.faces, t.face_normals, t.face_material, TABLE)  # the fBm, once per target
        self._tex = (baked.face_chart, baked.charts, baked.texels)
        self._rad = np.empty((rig.height, rig.width), np.float32)
        self._rays = None  # pixel rays for the Sun's glare, made on first need
        self.exposure: float | None = None  # exposure of the last picture (auto-exposure state)

    def reset(self) -> None:
        """Forget the auto-exposure state: the next picture is metered afresh."""
        self.exposure = None

    def render(self, r_CT_C: np.ndarray, q_TC: np.ndarray, sun_C: np.ndarray, frame: int = 0) -> StereoFrame:
        """Render the pair for one relative pose.

        Parameters
        ----------
        r_CT_C : (3,) ndarray
            Chaser -> target position in {C} [m].
        q_TC : (4,) ndarray
            Attitude of {T} relative to {C} (``D_TC``), scalar-last.
        sun_C : (3,) ndarray
            Direction toward the Sun in {C}.
        frame : int
            Frame index: selects the read-noise stream with ``sensor.seed``.

        Returns
        -------
        StereoFrame
        """
        r = np.asarray(r_CT_C, dtype=float)
        q = np.asarray(q_TC, dtype=float)
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise PortError(f"r_CT_C: expected 3 finite values, got {r.tolist()}")
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            raise PortError(f"q_TC: expected a non-zero finite quaternion, got {q.tolist()}")
        sun = np.asarray(sun_C, dtype=float)
        # no Sun direction (eclipse, or a master that hands over zeros before the plant
        # has produced its first outputs): render by Earth albedo alone, not an error
        eclipse = sun.shape == (3,) and np.isfinite(sun).all() and np.linalg.norm(sun) < 1e-12
        sun_T = sun_in_T(np.array([0.0, 1.0, 0.0]) if eclipse else sun, q)
        sun_K = None if eclipse else D_KC @ (sun / np.linalg.norm(sun))  # cameras are parallel to {K}
        self.backend.prepare(sun_T)
        out, sun_seen = [], False
        for cam in (0, 1):
            R, t = camera_pose(self.rig, r, q, cam)
            depth, fbuf, lit = self.backend.view(R, t)
            if eclipse:
                lit = np.zeros_like(lit)
            img, mask = np.empty(depth.shape, np.uint8), fbuf >= 0
            n = samples_at(self.samples, r)
            if n > 1:
                self._shade_area(R, t, n, sun_T, eclipse)
            else:
                R_Tcam = np.ascontiguousarray(R.T)
                # shade reads depth only where fbuf >= 0 (the background's inf is never read)
                self.k.shade(depth, fbuf, lit, R_Tcam, -R_Tcam @ t, self._intr,
                             self.target.face_normals, self.target.face_material, TABLE, self._tex, sun_T,
                             self.lighting.earth_albedo, self._rad)
            s = self.sensor
            if cam == 0:  # metered on the left picture, before the Sun is added; both cameras share it
                self.exposure = metered_exposure(self._rad, mask, s, self.exposure)
            if sun_K is not None:
                sun_seen |= self._add_sun(mask, sun_K)
            self.k.expose(self._rad, 255.0 * self.exposure, s.read_noise, int(s.seed), int(frame), cam, img)
            out.append((img, depth, mask))
        (left, depth, mask), (right, _, mask_r) = out
        return StereoFrame(left, right, depth, mask, mask_r, self.exposure, sun_seen)

    def _shade_area(self, R: np.ndarray, t: np.ndarray, n: int, sun_T: np.ndarray, eclipse: bool) -> None:
        """Radiance of each pixel as the mean of n x n sub-samples (edges, shadows and texture area-integrated)."""
        rect, depth, fbuf, lit, intr = self.backend.view_area(R, t, n)
        self._rad.fill(0.0)
        r0, r1, c0, c1 = (int(v) for v in rect)
        if r1 <= r0 or c1 <= c0:
            return
        if eclipse:
            lit = np.zeros_like(lit)
        fine = np.empty(depth.shape, np.float32)
        R_Tcam = np.ascontiguousarray(R.T)
        self.k.shade(depth, fbuf, lit, R_Tcam, -R_Tcam @ t, intr, self.target.face_normals, self.target.face_material,
                     TABLE, self._tex, sun_T, self.lighting.earth_albedo, fine)
        self._rad[r0:r1, c0:c1] = fine.reshape(r1 - r0, n, c1 - c0, n).mean(axis=(1, 3), dtype=np.float32)

    def _add_sun(self, target: np.ndarray, sun_K: np.ndarray) -> bool:
        """The Sun's disk and glare into the current radiance; True if in the field."""
        if self._rays is None:
            self._rays = pixel_rays(self.rig)
        return add_sun(self._rad, target, sun_K, self.rig, self.lighting, self._rays)
