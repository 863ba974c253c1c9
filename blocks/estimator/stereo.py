"""Area-based stereo matching: rectified grey pair -> 3-D points in {C}.

Terui §2.3, eqs. (1)-(3): for every left-image pixel (I, J) the disparity
``d*`` minimises the SAD over a (2 N1 + 1) x (2 N2 + 1) window between the left
image G0 and the right image shifted by d, F1(I, J, d) = G1(I + d, J). OpenCV's
``StereoBM`` is exactly that block-matching SAD search (square window, 1/16 px
sub-pixel refinement by a parabola through the SAD minimum), so it does the
search; this module adds what the paper puts around it:

* LoG band-pass pre-filter (paper) or StereoBM's own x-Sobel pre-filter;
* left-right consistency check (right-reference disparity by the flip trick:
  BM on the horizontally flipped, swapped pair);
* median filtering of the disparity map;
* sub-pixel refinement (:mod:`rpo.blocks.estimator.subpixel`: exact window-SSD
  minimum within +-1 px; BM's parabola locks thin-line texture to whole px);
* "curvature masking": StereoBM's texture threshold and uniqueness ratio
  (OpenCV does not expose the SAD curve; uniqueness is its discrete stand-in
  for a sharp minimum) plus a LoG-energy mask computed here;
* a dark-sky gate (no texture, no match: drop pixels darker than a threshold);
  this gate and the texture thresholds follow the image's bright level, and
  a pair with a large saturated area (the Sun in view) is refused
  (:mod:`rpo.blocks.estimator.image_quality`);
* reprojection by pinhole maths, 3-D position thresholding (depth gate) and
  thinning to a point budget (the paper keeps 1/30 of the points).

Frames: the rig's optical frame {K} (x right, y down, z boresight, origin at the
rig centre, left camera at -b/2 x_K) and the chaser body frame {C},
``v_C = D_KC.T v_K`` (``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cv2
import numpy as np

from rpo.blocks.errors import ParameterError, PortError
from rpo.blocks.estimator.beside import Beside
from rpo.blocks.estimator.image_quality import check_glare, relative_config
from rpo.blocks.estimator.stereo_config import StereoConfig  # re-exported: the stereo API in one import
from rpo.blocks.estimator.stereo_roi import crop_pair
from rpo.blocks.estimator.subpixel import refine_disparity

__all__ = ["StereoConfig", "StereoResult", "stereo_points", "disparity_map", "reproject"]


@dataclass(frozen=True)
class StereoResult:
    """Output of :func:`stereo_points`.

    Attributes
    ----------
    points_C : (n, 3) ndarray
        Measured surface points in the chaser frame {C} [m] (after thinning).
    pixels : (n, 2) ndarray
        Left-image (u, v) of each point [px].
    disparity : (H, W) float32 ndarray
        Filtered disparity map [px]; 0 where invalid. With ``subpixel_refine``
        the values at the kept pixels (``pixels``) are the refined ones.
    valid : (H, W) bool ndarray
        Pixels that passed every check (before thinning).
    n_valid : int
        ``valid.sum()``.
    """

    points_C: np.ndarray
    pixels: np.ndarray
    disparity: np.ndarray
    valid: np.ndarray
    n_valid: int

    @property
    def n_points(self) -> int:
        """Number of returned points."""
        return int(self.points_C.shape[0])


def check_image(name: str, img: Any, rig: Any) -> np.ndarray:
    """Check one grey image against the rig; raise PortError if unusable.

    Parameters
    ----------
    name : str
        Port name for the message (``img_left``).
    img : (H, W) uint8 ndarray
        8-bit grey image, H = rig.height, W = rig.width.
    rig : StereoRig
        Camera geometry.

    Returns
    -------
    (H, W) uint8 ndarray
        The image, C-contiguous.
    """
    if not isinstance(img, np.ndarray):
        raise PortError(f"{name}: expected a uint8 ndarray, got {type(img).__name__}")
    want = (int(rig.height), int(rig.width))
    if img.shape != want:
        raise PortError(f"{name}: image size {img.shape} (rows, cols) does not match the rig's {want}"
                        f" ({rig.width}x{rig.height} px, 8-bit grey)")
    if img.dtype != np.uint8:
        raise PortError(f"{name}: image dtype {img.dtype}, expected uint8 (8-bit grey), size {img.shape}")
    return np.ascontiguousarray(img)


@lru_cache(maxsize=16)
def _matcher(config: StereoConfig, search: str = "left") -> cv2.StereoBM:
    # One StereoBM object per configuration and search (``"left"``, ``"mirrored"``):
    # creation is cheap, but caching keeps its internal buffers between images,
    # and the two searches run at the same time, so they must not share one.
    bm = cv2.StereoBM.create(config.num_disparities, config.window)
    bm.setMinDisparity(config.min_disparity)
    bm.setPreFilterCap(config.prefilter_cap)
    bm.setTextureThreshold(config.texture_threshold)
    bm.setUniquenessRatio(config.uniqueness_ratio)
    bm.setSpeckleWindowSize(0)
    bm.setDisp12MaxDiff(-1)  # our own LR check (below) is exact; BM's is off
    if config.prefilter == "normalized":
        bm.setPreFilterType(cv2.STEREO_BM_PREFILTER_NORMALIZED_RESPONSE)
        bm.setPreFilterSize(9)
    else:
        # "log": the band-pass is done already, x-Sobel keeps it on the
        # horizontal gradient, which is what the epipolar search needs.
        bm.setPreFilterType(cv2.STEREO_BM_PREFILTER_XSOBEL)
    return bm


def log_filter(img: np.ndarray, sigma: float, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Laplacian of Gaussian of a grey image, as uint8 around 128 and raw.

    Returns
    -------
    out : (H, W) uint8 ndarray
        ``clip(128 - gain * LoG)`` (the paper's band-pass pre-filter).
    log : (H, W) float32 ndarray
        The raw LoG response [grey levels / px^2].
    """
    blurred = cv2.GaussianBlur(img.astype(np.float32), (0, 0), sigma)  # float: no re-quantisation
    log = cv2.Laplacian(blurred, cv2.CV_32F, ksize=3)
    out = np.clip(128.0 - gain * log, 0, 255).astype(np.uint8)
    return out, log


def disparity_map(left: np.ndarray, right: np.ndarray, config: StereoConfig, refine: bool | None = None) -> np.ndarray:
    """Left-reference disparity with LR check and median filter (eqs. 1-3).

    Parameters
    ----------
    left, right : (H, W) uint8 ndarray
        Rectified grey images (left = reference G0).
    config : StereoConfig
        Matching parameters.

    Returns
    -------
    (H, W) float32 ndarray
        Disparity [px] (BM's 1/16 px, or refined), 0 where invalid.
    """
    if config.prefilter == "log":
        left_f, log = log_filter(left, config.log_sigma, config.log_gain)
        right_f, _ = log_filter(right, config.log_sigma, config.log_gain)
    else:
        left_f, right_f, log = left, right, None
    invalid_level = (config.min_disparity - 1) * 16
    mirrored = None
    if config.lr_max_diff >= 0:
        # Right-reference disparity by the flip trick: in mirrored images the
        # right view becomes a left view with the same positive disparities.
        # The search does not depend on the left one: it runs on a second core meanwhile.
        mirrored = Beside(_matcher(config, "mirrored").compute,
                           np.ascontiguousarray(right_f[:, ::-1]), np.ascontiguousarray(left_f[:, ::-1]))
    raw = _matcher(config).compute(left_f, right_f)  # int16, 1/16 px
    raw_r = mirrored.result() if mirrored is not None else None
    # the checks as whole-crop masks: on a crop that is mostly target, cheaper
    # than gathering BM's matched pixels one by one
    keep = raw > invalid_level
    if config.dark_threshold > 0:
        keep &= left >= config.dark_threshold
    if raw_r is not None:
        keep &= _lr_consistent(raw, raw_r, invalid_level, config.lr_max_diff)
    if config.log_energy_min > 0:
        if log is None:
            _, log = log_filter(left, config.log_sigma, 1.0)
        keep &= cv2.blur(np.abs(log), (config.window, config.window)) >= config.log_energy_min
    disp = raw * np.float32(1.0 / 16.0)  # float32, exact (multiples of 1/16)
    disp[~keep] = 0.0
    if config.median_ksize:
        # Median over the map with invalid = 0: isolated matches surrounded by
        # failures are pulled to 0 and dropped (speckle removal).
        med = cv2.medianBlur(disp, config.median_ksize)
        med[disp == 0] = 0.0
        med[med < max(config.min_disparity, 0) + 0.5] = 0.0
        disp = med
    if config.subpixel_refine if refine is None else refine:
        disp = refine_disparity(left, right, disp, config.window, config.subpixel_sigma, dark=config.dark_threshold)
    return disp


def _lr_consistent(raw: np.ndarray, raw_r_mirrored: np.ndarray, invalid_level: int, max_diff: float) -> np.ndarray:
    """Left-right check: the right-reference disparity at ``u - d`` agrees within ``max_diff`` [px].

    ``raw_r_mirrored`` is BM's disparity of the mirrored, swapped pair (1/16 px),
    column ``cols - 1 - x`` holding the right image's column x.
    """
    rows, cols = raw.shape
    d16 = raw.astype(np.int32)
    ur = np.arange(cols, dtype=np.int32) - ((d16 + 8) >> 4)  # nearest right pixel u - d
    inside = (ur >= 0) & (ur < cols)
    np.clip(ur, 0, cols - 1, out=ur)
    # column cols - 1 - ur of the same row, by flat index: take_along_axis builds index grids (3x the time)
    flat = np.subtract(np.arange(rows, dtype=np.int32)[:, None] * cols + (cols - 1), ur, out=ur)
    d_r = np.take(raw_r_mirrored, flat)
    diff = np.abs(np.subtract(d16, d_r, out=d16), out=d16)
    # whole 1/16 px steps: |diff| <= 16 max_diff holds exactly when |diff| <= floor(16 max_diff)
    return inside & (d_r > invalid_level) & (diff <= int(np.floor(16.0 * max_diff)))


def reproject(u: np.ndarray, v: np.ndarray, d: np.ndarray, rig: Any) -> np.ndarray:
    """Pinhole triangulation of left pixels with disparity into {K}.

    Parameters
    ----------
    u, v : (n,) ndarray
        Left-image column and row [px].
    d : (n,) ndarray
        Disparity u_left - u_right [px], > 0.
    rig : StereoRig
        fx, fy, cx, cy [px], baseline [m].

    Returns
    -------
    (n, 3) ndarray
        Points in the rig's optical frame {K} [m] (origin at the rig centre).
    """
    z = rig.fx * rig.baseline / d
    x = (u - rig.cx) * z / rig.fx - 0.5 * rig.baseline  # left camera sits at -b/2 x_K
    y = (v - rig.cy) * z / rig.fy
    return np.column_stack((x, y, z))


def _empty(shape: tuple[int, int]) -> StereoResult:
    return StereoResult(np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(shape, np.float32),
                        np.zeros(shape, bool), 0)


def _checked_pair(left: Any, right: Any, rig: Any, config: StereoConfig) -> tuple[np.ndarray, np.ndarray]:
    """Both images checked against the rig, and big enough for the matcher."""
    left = check_image("img_left", left, rig)
    right = check_image("img_right", right, rig)
    shape = left.shape
    if shape[1] < config.num_disparities + config.window + 2 or shape[0] < config.window + 2:
        raise ParameterError(f"stereo: image {shape[1]}x{shape[0]} px too small for window {config.window} "
                             f"and {config.num_disparities} disparities")
    return left, right


def _lit_region(left: np.ndarray, roi: Any, config: StereoConfig) -> tuple[int, int, int, int] | None:
    """The ROI (whole image if None) shrunk to its lit pixels' bounding box: ``(u0, v0, u1, v1)``.

    Matching outside it cannot change the result: the dark-sky gate drops every
    pixel there (0 before the median filter either way). The box keeps a margin
    wider than the pre-filters' reach (LoG: 4 sigma + 1, BM's normalised
    response: 4 px), so the filtered values the lit pixels see are those of the
    ROI's crop. None when nothing is lit (or the ROI is outside the image).
    """
    h, w = left.shape
    if roi is None:
        u0, v0, u1, v1 = 0, 0, w, h
    else:
        u0, v0, u1, v1 = (int(round(float(x))) for x in roi)
        u0, u1, v0, v1 = max(u0, 0), min(u1, w), max(v0, 0), min(v1, h)
        if u1 <= u0 or v1 <= v0:
            return None
    if config.dark_threshold <= 0:
        return u0, v0, u1, v1
    lit = left[v0:v1, u0:u1] >= config.dark_threshold
    rows, cols = np.flatnonzero(lit.any(axis=1)), np.flatnonzero(lit.any(axis=0))
    if rows.size == 0:
        return None
    m = max(int(np.ceil(4.0 * config.log_sigma)) + 2, 6)
    return (max(u0 + int(cols[0]) - m, u0), max(v0 + int(rows[0]) - m, v0),
            min(u0 + int(cols[-1]) + 1 + m, u1), min(v0 + int(rows[-1]) + 1 + m, v1))


def _coarse_disparity(left: np.ndarray, right: np.ndarray, config: StereoConfig,
                      region: tuple[int, int, int, int]) -> tuple[np.ndarray, int, int]:
    """Unrefined disparity of ``region = (u0, v0, u1, v1)``, and the region's corner ``v0, u0``.

    Only the crop BM needs for the region is matched (the whole pair when the
    region is the whole image).
    """
    # zero-padded where the search runs off the image (a target filling the view at close range)
    lc, rc, (dv, du), (v0, v1), (u0, u1) = crop_pair(left, right, region, config)
    crop = disparity_map(lc, rc, config, refine=False)
    return crop[dv:dv + v1 - v0, du:du + u1 - u0], v0, u0


def _depth_gated(block: np.ndarray, corner: tuple[int, int], rig: Any,
                 config: StereoConfig) -> tuple[np.ndarray, ...]:
    """Matched pixels of a disparity block inside the depth gate: ``u, v, d`` (image pixels, float64 px)."""
    flat = np.flatnonzero(block > 0)  # raster order, as in the whole image; flat: 2-D gathers cost 3x
    d = np.take(block, flat).astype(float)
    z = rig.fx * rig.baseline / d  # reproject's depth, to the bit
    gate = (z >= config.z_min) & (z <= config.z_max)
    vb, ub = np.divmod(flat[gate], block.shape[1])
    return ub + corner[1], vb + corner[0], d[gate]


def _thinned(u: np.ndarray, v: np.ndarray, d: np.ndarray, config: StereoConfig) -> tuple[np.ndarray, ...]:
    """A seeded random ``thin_fraction`` of the points, capped at ``max_points``, in pixel order."""
    n_valid = int(u.size)
    n_keep = int(np.ceil(n_valid * config.thin_fraction))
    if config.max_points:
        n_keep = min(n_keep, config.max_points)
    if n_keep < n_valid:
        # sorted: the points keep the raster order of the pixels whatever the draw
        idx = np.sort(np.random.default_rng(config.seed).choice(n_valid, n_keep, replace=False))
        u, v, d = u[idx], v[idx], d[idx]
    return u, v, d


def stereo_points(left: np.ndarray, right: np.ndarray, rig: Any, config: StereoConfig = StereoConfig(),
                  roi: Any = None) -> StereoResult:
    """Measured 3-D points of the target surface from a stereo pair.

    Parameters
    ----------
    left, right : (H, W) uint8 ndarray
        Rectified 8-bit grey images of the left (reference) and right camera.
    rig : StereoRig
        Rig geometry (``rpo.blocks.scene.StereoRig``): width, height, fx, fy,
        cx, cy [px], baseline [m], D_KC (3, 3).
    config : StereoConfig
        Matching, filtering and thinning parameters.
    roi : (4,) sequence of int, optional
        Left-image region ``(u0, v0, u1, v1)`` [px], half-open, e.g. the
        target's projection at the predicted pose; only it is matched.

    Returns
    -------
    StereoResult
        Points in {C}, their pixels, the disparity map and the valid mask. An
        image without texture (black) gives zero points, not an exception.

    Raises
    ------
    PortError
        Wrong image size, dtype or type; or
        :class:`~rpo.blocks.estimator.image_quality.ImageQualityError`
        (a PortError) for a pair with more than ``config.max_saturated``
        of its pixels saturated.

    Notes
    -----
    The gates of ``config`` are scaled to the left image's bright level when
    ``config.relative_gates`` (:func:`~rpo.blocks.estimator.image_quality.relative_config`);
    :func:`disparity_map` takes its configuration as given.

    References
    ----------
    Terui, §2.3, eqs. (1)-(3); Fig. 5.
    """
    left, right = _checked_pair(left, right, rig, config)
    check_glare(left, right, config.max_saturated)
    config = relative_config(left, config)  # whole image: a crop's statistics would depend on the ROI
    region = _lit_region(left, roi, config)
    if region is None:
        return _empty(left.shape)
    block, v0, u0 = _coarse_disparity(left, right, config, region)
    u, v, d = _depth_gated(block, (v0, u0), rig, config)
    flat = v * left.shape[1] + u  # scattered by flat index: 2-D fancy indexing costs ~2x
    disp = np.zeros(left.shape, np.float32)
    disp.ravel()[flat] = d  # float32 -> float64 -> float32: the block's values
    valid = np.zeros(left.shape, bool)
    valid.ravel()[flat] = True
    n_valid = int(u.size)
    u, v, d = _thinned(u, v, d, config)
    # the sub-pixel refinement runs after the thinning, on the kept pixels only
    if config.subpixel_refine and u.size:
        disp = refine_disparity(left, right, disp, config.window, config.subpixel_sigma,
                                dark=config.dark_threshold, pixels=(v, u))
        d = disp[v, u].astype(float)
    p_K = reproject(u.astype(float), v.astype(float), d, rig)
    points_C = p_K @ np.asarray(rig.D_KC, dtype=float)  # row form of v_C = D_KC.T v_K
    pixels = np.column_stack((u, v)).astype(float)
    return StereoResult(points_C, pixels, disp, valid, n_valid)
