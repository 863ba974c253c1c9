"""The stereo rig: two parallel pinhole cameras mounted in the chaser frame {C}.

The geometry both the camera (image formation, ``renderer/``) and the
vision estimator (:mod:`rpo.blocks.estimator`) use, so it lives below both.

Conventions (``docs/conventions.md``, ``docs/renderer.md``):

* {K} is the rig's optical frame: x right, y down, z boresight; ``v_K = D_KC v_C``
  with the boresight (line of sight) along ``-Y_C``.
* The left camera sits at ``-b/2 x_K``, the right at ``+b/2 x_K``; both have
  the axes of {K} (parallel optical axes, no distortion, square pixels).
* Pixel coordinates are OpenCV's: ``(u, v)`` = (column, row), the centre of
  pixel ``[row, col]`` is at ``u = col, v = row`` exactly, so the principal
  point of a ``W x H`` image is ``((W - 1) / 2, (H - 1) / 2)``.
* Depth is the distance along the optical axis ``z_K`` (not the range) and is
  the same for both cameras; disparity ``d = u_left - u_right = fx b / z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpo.blocks.errors import ParameterError

#: Camera mounting in the chaser body: ``v_K = D_KC @ v_C`` (docs/conventions.md).
D_KC = np.array([[-1.0, 0.0, 0.0],
                 [0.0, 0.0, -1.0],
                 [0.0, -1.0, 0.0]])

#: Boresight (line of sight) in {C}: the optical axis ``z_K`` seen in {C}, i.e. the
#: third row of :data:`D_KC` (``-Y_C``), so mounting and LOS cannot disagree.
R_LOS_C = D_KC[2].copy()

# shared module constants: read-only, so no caller can bend the mounting for everyone
D_KC.flags.writeable = False
R_LOS_C.flags.writeable = False


@dataclass(frozen=True)
class StereoRig:
    """Two parallel pinhole cameras, baseline along ``x_K``.

    Parameters
    ----------
    width, height : int
        Image size [px].
    hfov_deg : float
        Full horizontal field of view [deg], in (0, 180).
    baseline : float
        Distance between the two optical centres [m], > 0.
    """

    width: int = 640
    height: int = 480
    hfov_deg: float = 35.0
    baseline: float = 0.4

    def __post_init__(self) -> None:
        problems = []
        if int(self.width) != self.width or self.width < 2:
            problems.append(f"width must be an integer >= 2, got {self.width!r}")
        if int(self.height) != self.height or self.height < 2:
            problems.append(f"height must be an integer >= 2, got {self.height!r}")
        if not (0.0 < float(self.hfov_deg) < 180.0):
            problems.append(f"hfov_deg must be in (0, 180) deg, got {self.hfov_deg!r}")
        if not (float(self.baseline) > 0.0 and math.isfinite(self.baseline)):
            problems.append(f"baseline must be > 0 m, got {self.baseline!r}")
        if problems:
            raise ParameterError("StereoRig: " + "; ".join(problems))

    # -- intrinsics -------------------------------------------------------
    @property
    def fx(self) -> float:
        """Focal length in pixels, from the full horizontal FOV over ``width`` px."""
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy(self) -> float:
        """Vertical focal length [px] (square pixels: equal to ``fx``)."""
        return self.fx

    @property
    def cx(self) -> float:
        """Principal point column [px], image centre ``(W - 1) / 2``."""
        return 0.5 * (self.width - 1)

    @property
    def cy(self) -> float:
        """Principal point row [px], image centre ``(H - 1) / 2``."""
        return 0.5 * (self.height - 1)

    @property
    def K(self) -> np.ndarray:
        """``(3, 3)`` camera matrix, the same for both cameras."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def D_KC(self) -> np.ndarray:
        """``(3, 3)`` rotation {C} -> {K} of the mounting (a copy)."""
        return D_KC.copy()

    @property
    def Q(self) -> np.ndarray:
        """``(4, 4)`` disparity-to-depth matrix for ``cv2.reprojectImageTo3D``.

        Same layout as ``cv2.stereoRectify``'s ``Q`` with the right camera at
        ``Tx = -b`` from the left: pixel ``(u, v)`` of the *left* image with
        disparity ``d`` [px] maps to ``(x, y, z)`` in the left camera's frame
        (axes of {K}, origin at the left optical centre) [m]. Pass a float
        disparity in pixels (StereoBM's fixed-point output divided by 16).
        Use :meth:`left_camera_to_C` to get {C} coordinates.
        """
        f, b = self.fx, self.baseline
        return np.array([[1.0, 0.0, 0.0, -self.cx],
                         [0.0, 1.0, 0.0, -self.cy],
                         [0.0, 0.0, 0.0, f],
                         [0.0, 0.0, 1.0 / b, 0.0]])

    def disparity(self, depth: np.ndarray | float) -> np.ndarray | float:
        """Disparity ``fx b / z`` [px] of a point at depth ``z`` [m]."""
        return self.fx * self.baseline / np.asarray(depth, dtype=float)

    # -- extrinsics -------------------------------------------------------
    @property
    def left_centre_K(self) -> np.ndarray:
        """``(3,)`` left optical centre in {K} [m]."""
        return np.array([-0.5 * self.baseline, 0.0, 0.0])

    @property
    def right_centre_K(self) -> np.ndarray:
        """``(3,)`` right optical centre in {K} [m]."""
        return np.array([0.5 * self.baseline, 0.0, 0.0])

    def left_camera_to_C(self, points_L: np.ndarray) -> np.ndarray:
        """Points in the left camera frame -> {C}.

        Parameters
        ----------
        points_L : (..., 3) ndarray
            Coordinates along the axes of {K}, origin at the left optical
            centre [m] (what ``cv2.reprojectImageTo3D(disp, rig.Q)`` returns).

        Returns
        -------
        (..., 3) ndarray
            The same points in {C}, origin at the rig centre [m].
        """
        points_K = np.asarray(points_L, dtype=float) + self.left_centre_K
        return points_K @ D_KC  # row-vector form of D_KC.T @ p_K

    def left_rays_C(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The left camera's rays through pixels ``(u, v)``, in {C}.

        Parameters
        ----------
        u, v : ndarray
            Left-image column and row [px], any same shape.

        Returns
        -------
        o_C : (3,) ndarray
            The left optical centre in {C} [m].
        k_C : (n, 3) ndarray
            One direction per pixel, in {C}, scaled to unit depth along z_K: the
            ray's point at depth ``z`` is ``o_C + z k_C``.
        """
        k_K = np.stack(((np.asarray(u, float) - self.cx) / self.fx, (np.asarray(v, float) - self.cy) / self.fy,
                        np.ones(np.shape(u))), axis=-1).reshape(-1, 3)
        return D_KC.T @ self.left_centre_K, k_K @ D_KC  # row-vector form of D_KC.T @ k_K (D_KC: {C} -> {K})

    def reproject(self, u: np.ndarray, v: np.ndarray, disparity: np.ndarray) -> np.ndarray:
        """Left-image pixels with disparity -> points in {C}.

        Parameters
        ----------
        u, v : (n,) ndarray
            Left-image column and row [px].
        disparity : (n,) ndarray
            ``u_left - u_right`` [px], > 0.

        Returns
        -------
        (n, 3) ndarray
            Points in {C} [m].
        """
        d = np.asarray(disparity, dtype=float)
        z = self.fx * self.baseline / d
        x = (np.asarray(u, dtype=float) - self.cx) * z / self.fx
        y = (np.asarray(v, dtype=float) - self.cy) * z / self.fy
        return self.left_camera_to_C(np.stack([x, y, z], axis=-1))

    def project(self, points_C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project points given in {C} into both images.

        Parameters
        ----------
        points_C : (n, 3) or (3,) ndarray
            Points relative to the rig centre, in {C} [m].

        Returns
        -------
        uv_left, uv_right : (n, 2) ndarray
            Pixel coordinates ``(u, v)`` [px] (NaN for points with depth <= 0).
        depth : (n,) ndarray
            Depth along the optical axis [m] (<= 0: behind the cameras).
        """
        p_K = np.atleast_2d(np.asarray(points_C, dtype=float)) @ D_KC.T
        z = p_K[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_z = np.where(z > 0.0, 1.0 / z, np.nan)
        v = self.fy * p_K[:, 1] * inv_z + self.cy
        u_l = self.fx * (p_K[:, 0] + 0.5 * self.baseline) * inv_z + self.cx
        u_r = self.fx * (p_K[:, 0] - 0.5 * self.baseline) * inv_z + self.cx
        return np.stack([u_l, v], axis=1), np.stack([u_r, v], axis=1), z
