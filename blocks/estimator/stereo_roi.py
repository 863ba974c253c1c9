"""The image crop that stereo matching needs for a region of interest.

Matching only the predicted target region (from the front-surface model)
halves the stereo time; the crop must still hold every column StereoBM's
search and the left-right check look at.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rpo.blocks.frames import dcm

#: Largest disparity search the range sizing asks for [px] (a 5 m range at the
#: default rig needs about 100 px; StereoBM leaves the leftmost columns unmatched).
MAX_DISPARITIES = 256
#: Margin on the predicted largest disparity: the prediction's range error.
DISPARITY_MARGIN = 1.2


def nearest_depth(vertices_T: np.ndarray, q_TC: np.ndarray, r_CT_C: np.ndarray, rig: Any) -> float:
    """Depth z_K of the target's nearest vertex at a pose [m] (inf if none is in front).

    Parameters
    ----------
    vertices_T : (n, 3) ndarray
        Model vertices in {T} [m].
    q_TC : (4,) ndarray
        Quaternion {C}->{T}, scalar-last.
    r_CT_C : (3,) ndarray
        Chaser->target position in {C} [m].
    rig : StereoRig
        Camera geometry (``D_KC``).
    """
    p_C = np.asarray(vertices_T, float) @ dcm(q_TC) + np.asarray(r_CT_C, float)  # D_CT X_T = X_T @ D_TC
    z = p_C @ np.asarray(rig.D_KC, float)[2]
    z = z[z > 0.0]
    return float(z.min()) if z.size else math.inf


def disparities_for(z_near: float, rig: Any, margin: float = DISPARITY_MARGIN,
                    largest: int = MAX_DISPARITIES) -> int:
    """StereoBM's ``num_disparities`` for a target whose nearest point is at depth ``z_near``.

    Parameters
    ----------
    z_near : float
        Predicted depth of the nearest target point [m].
    rig : StereoRig
        Camera geometry (disparity ``d = fx b / z``).
    margin : float
        Factor on the largest predicted disparity (prediction error).
    largest : int
        Upper clamp [px], a multiple of 16.

    Returns
    -------
    int
        ``margin fx b / z_near`` rounded up to a multiple of 16, in [16, largest].
    """
    if not z_near > 0.0:
        return largest
    d = margin * rig.fx * rig.baseline / z_near
    return int(min(max(16 * math.ceil(d / 16.0), 16), largest)) if math.isfinite(d) else 16



def crop_slices(roi: Any, config: Any, shape: tuple[int, int]) -> tuple | None:
    """Crop of the pair that BM needs for a region of interest ``(u0, v0, u1, v1)`` [px].

    Returns ``(rows, cols, (v0, v1), (u0, u1))``: the crop's slices and the
    ROI clipped to the image; ``None`` when the ROI lies outside the image.
    """
    # The crop keeps every column BM needs: the search runs dmax to the left
    # of a left pixel, the flipped (right-reference) search dmax to the right.
    h, w = shape
    u0, v0, u1, v1 = (int(round(float(x))) for x in roi)
    u0, u1, v0, v1 = max(u0, 0), min(u1, w), max(v0, 0), min(v1, h)
    if u1 <= u0 or v1 <= v0:
        return None
    half = config.window // 2
    dmax = config.min_disparity + config.num_disparities
    cu0, cu1 = _at_least(u0 - dmax - half - 1, u1 + dmax + half + 1, dmax + config.window + 2, w)
    cv0, cv1 = _at_least(v0 - half - 1, v1 + half + 1, config.window + 2, h)
    return slice(cv0, cv1), slice(cu0, cu1), (v0, v1), (u0, u1)


def crop_pair(left: np.ndarray, right: np.ndarray, roi: Any, config: Any) -> tuple | None:
    """The pair's crop for a region, zero-padded where BM's search runs off the image.

    StereoBM leaves the ``num_disparities + window / 2`` columns at the left
    edge of its input unmatched (and the flipped, right-reference search the
    same at the right edge). At close range the target fills the image and
    the range-sized search is wide (~110 px at 5 m, up to 256 when
    acquiring), so a crop clipped at the image edge lost up to 80 % of the
    width. Black columns beyond the edge are what the camera sees there (no
    target: the dark-sky gate drops them), so every pixel of the region gets
    the full search. Inside the image the crop is :func:`crop_slices`' one.

    Parameters
    ----------
    left, right : (H, W) uint8 ndarray
        Rectified images.
    roi : (4,) sequence of int
        Region ``(u0, v0, u1, v1)`` [px], half-open.
    config : StereoConfig
        ``window``, ``min_disparity`` and ``num_disparities`` size the crop.

    Returns
    -------
    tuple or None
        ``(left_crop, right_crop, (dv, du), (v0, v1), (u0, u1))``: the crops,
        the region's corner inside them and the region clipped to the image;
        None when the region lies outside the image.
    """
    sl = crop_slices(roi, config, left.shape)
    if sl is None:
        return None
    rows, cols, (v0, v1), (u0, u1) = sl
    w = left.shape[1]
    reach = config.min_disparity + config.num_disparities + config.window // 2 + 1
    pad_l, pad_r = max(reach - u0, 0), max(u1 + reach - w, 0)
    if pad_l == 0 and pad_r == 0:  # the search fits: no copy, the same crop as before
        return left[rows, cols], right[rows, cols], (v0 - rows.start, u0 - cols.start), (v0, v1), (u0, u1)
    a, b = max(u0 - reach, 0), min(u1 + reach, w)
    widths = ((0, 0), (pad_l, pad_r))
    lc, rc = (np.pad(img[rows, a:b], widths) for img in (left, right))
    return lc, rc, (v0 - rows.start, u0 - a + pad_l), (v0, v1), (u0, u1)


def _at_least(a: int, b: int, size: int, n: int) -> tuple[int, int]:
    # [a, b) clipped to [0, n) and grown to ``size`` (StereoBM refuses crops
    # smaller than its window and search range, e.g. at an image corner)
    a, b = max(a, 0), min(b, n)
    if b - a < size:
        a = max(min(a, n - size), 0)
        b = min(a + size, n)
    return a, b
