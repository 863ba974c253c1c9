"""The image crop that stereo matching needs for a region of interest.

Matching only the predicted target region (from the front-surface model)
halves the stereo time; the crop must still hold every column StereoBM's
search and the left-right check look at.
"""

from __future__ import annotations

from typing import Any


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


def _at_least(a: int, b: int, size: int, n: int) -> tuple[int, int]:
    # [a, b) clipped to [0, n) and grown to ``size`` (StereoBM refuses crops
    # smaller than its window and search range, e.g. at an image corner)
    a, b = max(a, 0), min(b, n)
    if b - a < size:
        a = max(min(a, n - size), 0)
        b = min(a + size, n)
    return a, b
