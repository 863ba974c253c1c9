"""numba z-buffer rasteriser of the renderer (view and shadow map).

Self-contained on purpose (imports only ``math``, ``numpy`` and ``numba``),
loaded like :mod:`rpo.renderer.kernels` through :mod:`rpo.renderer._jit`
from a stable path so that numba's on-disk cache survives FMU extraction.
"""

import math

import numpy as np
from numba import njit, parallel_chunksize, prange


@njit(cache=True, inline="always")
def _span(lo, hi, a, b, sgn, tol):
    # Narrow [lo, hi] to the columns px where sgn * (a - b px) >= 0, widened by 2 px so
    # that every column the exact per-pixel test accepts stays in (tol bounds its round-off).
    if abs(b) <= tol:
        return lo, hi
    x = a / b
    if sgn * b > 0.0:  # px <= x
        return (lo, hi) if x >= hi else (lo, lo - 1) if x < lo - 3 else (lo, min(hi, int(math.floor(x)) + 2))
    return (lo, hi) if x <= lo else (hi + 1, hi) if x > hi + 3 else (max(lo, int(math.ceil(x)) - 2), hi)


@njit(cache=True)
def _raster_face(f, sx, sy, q, faces, qbuf, fbuf, r0, r1, shadow):
    """Draw face ``f`` into rows ``r0..r1-1`` (the per-pixel test and ``q`` of a plain bbox scan)."""
    W = qbuf.shape[1]
    i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
    x0, y0, x1, y1, x2, y2 = sx[i0], sy[i0], sx[i1], sy[i1], sx[i2], sy[i2]
    ymin, ymax = max(r0, int(math.ceil(min(y0, y1, y2)))), min(r1 - 1, int(math.floor(max(y0, y1, y2))))
    xmin, xmax = max(0, int(math.ceil(min(x0, x1, x2)))), min(W - 1, int(math.floor(max(x0, x1, x2))))
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if ymin > ymax or xmin > xmax or abs(area) < 1e-12:
        return
    inv = 1.0 / area
    sgn = 1.0 if area > 0.0 else -1.0
    q0, q1, q2 = q[i0], q[i1], q[i2]
    # round-off of an edge function: a few ulps of the largest product of coordinates
    big = max(abs(x0), abs(x1), abs(x2), abs(y0), abs(y1), abs(y2), float(W), float(qbuf.shape[0]))
    tol = 1e-10 * big * big
    for yy in range(ymin, ymax + 1):
        py = float(yy)
        # each edge function is linear in px: a - b px; keep the columns inside all three
        lo, hi = _span(xmin, xmax, x1 * (y2 - py) - x2 * (y1 - py), y2 - y1, sgn, tol)
        lo, hi = _span(lo, hi, x2 * (y0 - py) - x0 * (y2 - py), y0 - y2, sgn, tol)
        lo, hi = _span(lo, hi, x0 * (y1 - py) - x1 * (y0 - py), y1 - y0, sgn, tol)
        for xx in range(lo, hi + 1):
            px = float(xx)
            w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) * inv
            w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) * inv
            w2 = 1.0 - w0 - w1
            if w0 >= 0.0 and w1 >= 0.0 and w2 >= 0.0:
                qq = w0 * q0 + w1 * q1 + w2 * q2
                if qq > qbuf[yy, xx]:
                    if shadow:
                        qbuf[yy, xx] = np.float32(qq)
                    else:
                        qbuf[yy, xx] = qq
                        fbuf[yy, xx] = f


@njit(parallel=True, cache=True)
def _rasterise(sx, sy, q, ok, faces, qbuf, fbuf, n_bands, clear, rows, shadow):
    """Z-buffer rasteriser: keep the largest interpolated ``q`` per pixel.

    ``sx``, ``sy`` (V,): vertex positions in pixels (column, row), pixel
    ``[r, c]`` sampled at ``(c, r)``; ``q`` (V,): linear in screen space,
    larger = nearer (``1/z``, or height toward the sun for the shadow map);
    ``ok`` (F,) bool: faces to draw; ``faces`` (F, 3) int32. ``qbuf`` (H, W)
    float64 (``-inf``) and ``fbuf`` (H, W) int32 face index (``-1``) where
    nothing is drawn, in/out. ``n_bands`` row bands in parallel (one thread
    each: no write races) over the rows ``rows`` (2,) that hold every face to
    draw, after clearing the rows and columns ``clear`` (r0, r1, c0, c1),
    half-open: where the previous call drew, the rest being clear already.
    ``shadow``: a shadow map, heights rounded to float32 (plenty there) in the
    float64 ``qbuf`` and no face indices (``fbuf`` untouched), so that one
    compiled signature serves both uses.
    """
    F = faces.shape[0]
    lo, hi = min(clear[0], rows[0]), max(clear[1], rows[1])
    for band in prange(n_bands):  # one parallel loop: each parfor costs ~1 s of cold compilation
        r0, r1 = lo + band * (hi - lo) // n_bands, lo + (band + 1) * (hi - lo) // n_bands
        for r in range(max(r0, clear[0]), min(r1, clear[1])):
            for c in range(clear[2], clear[3]):
                qbuf[r, c] = -np.inf
                if not shadow:
                    fbuf[r, c] = -1
        for f in range(F):
            if ok[f]:
                _raster_face(f, sx, sy, q, faces, qbuf, fbuf, r0, r1, shadow)


def rasterise(*args):
    """:func:`_rasterise` with its bands handed out one per chunk, to whichever thread is free."""
    with parallel_chunksize(1):  # set here, not in the kernel: that would defeat numba's cache
        return _rasterise(*args)
