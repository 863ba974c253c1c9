"""Sub-pixel disparity refinement after StereoBM: exact window-SSD minimum.

StereoBM's 1/16 px comes from a parabola through the SAD at the three whole
disparities around the minimum. On thin-line texture (the solar-cell grid of
the paddle, lines narrower than a pixel) the SAD curve is V-shaped and flat at
the bottom, the parabola fit is biased towards whole pixels ("pixel locking"):
measured on the rendered paddle at 18 m, true disparities 19.58-19.65 px came
out clustered at 19 and 20 px, two depth sheets +-0.3-0.4 m apart, which tilts
the ICP attitude by up to 3 deg.

OpenCV has no continuous (interpolated) block-matching refinement for StereoBM
(StereoSGBM has the same parabola fit; ``cv2.ximgproc`` is not in
opencv-python-headless), so it is written here, vectorised with OpenCV box
filters. For each valid left pixel c with BM disparity d_BM the cost is the
sum of squared differences over the same square window as BM,

    Q(c, d) = sum_{x in W(c)} w(x) ( L(x) - R(x - d) - mean_W )^2,

with both images Gaussian-smoothed (sigma ~ 0.5 px: band-limits the grid so
interpolation is meaningful) and R interpolated linearly between whole
pixels. For d = k + f (k whole, 0 <= f <= 1),
R(x - d) = R_k(x) - f D_k(x) with R_k(x) = R(x - k), D_k = R_k - R_{k+1}, so

    Q(c, k + f) = A_k(c) + 2 f B_k(c) + f^2 C_k(c),
    A_k = box(e_k^2), B_k = box(e_k D_k), C_k = box(D_k^2), e_k = L - R_k,

a quadratic in f whose three coefficients are window sums (cv2.boxFilter);
the window mean of the difference is taken out (zero-mean SSD: immune to a
brightness offset between the cameras) and dark-sky pixels get w = 0, which
keeps the cost quadratic (two more window sums).
Minimising it exactly on every whole-pixel interval within +-``max_dev`` of
d_BM gives the continuous SSD minimum; a refined value is kept only where its
cost is below the cost at d_BM itself (same formula), so the refinement never
makes a match worse by its own measure and never moves more than ``max_dev``.

Where it applies (real images): on a real textured pair with ground truth
(Middlebury motorcycle, ``skimage.data.stereo_motorcycle``) the continuous
SSD minimum is a noisier estimator than BM's parabola on its x-Sobel SAD: applied
everywhere it raised the median error 0.132 -> 0.193 px and the > 1 px rate
5.4 -> 8.6 % (window 9). BM is only biased where it *locks*: a region whose
disparities sit on whole pixels far more often than chance. So a pixel is
refined only where within ``lock_window`` of it at least ``lock_fraction``
of BM's disparities lie within 1/16 px of a whole pixel (chance: 3/16, BM
quantises to 1/16 px); optionally also only where the refined SSD is at most
``1 - min_gain`` of the SSD at d_BM (0 by default: any drop). Measured numbers
in ``docs/blocks/vision.md`` (sub-pixel on a real stereo pair).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["LOCK_FRACTION", "LOCK_WINDOW", "MIN_GAIN", "locked_share", "locked_share_at", "refine_disparity",
           "window_ssd"]

#: Refinement gate (module docstring), chosen on the Middlebury motorcycle pair
#: and the rendered paddle (docs/blocks/vision.md): neighbourhood side [px], least
#: share of whole-pixel BM disparities (chance 3/16), least relative SSD drop (a
#: drop of >= 0.5 was no better on either pair and moved the libcosim-vs-FMPy closed loop
#: outside its 0.25 m agreement: tests/systems/test_proximity.py).
LOCK_WINDOW, LOCK_FRACTION, MIN_GAIN = 129, 0.3, 0.0
_LOCK_TOL = 1.0 / 16.0 + 1e-3  # BM's 1/16 px steps: k and k +- 1/16 count as whole


def _smooth(img: np.ndarray, sigma: float) -> np.ndarray:
    out = img.astype(np.float32)
    return cv2.GaussianBlur(out, (0, 0), sigma) if sigma > 0 else out


def _band(left: np.ndarray, right: np.ndarray, sigma: float, dark: int,
          rows: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed L, R and the weight W, full size but filled only in ``rows`` (the window sums' reach).

    The band is blurred with a margin wider than the Gaussian's radius (OpenCV
    takes 4 sigma) or up to the image edge, so its values equal those of the
    whole blurred image.
    """
    n = left.shape[0]
    a, b = max(rows[0], 0), min(rows[1], n)
    pad = int(np.ceil(4.0 * sigma)) + 2
    p0, p1 = max(a - pad, 0), min(b + pad, n)
    out = [np.zeros(left.shape, np.float32) for _ in range(3)]
    out[0][a:b] = _smooth(left[p0:p1], sigma)[a - p0:b - p0]
    out[1][a:b] = _smooth(right[p0:p1], sigma)[a - p0:b - p0]
    out[2][a:b] = left[a:b] >= dark
    return out[0], out[1], out[2]


def _level_sums(L: np.ndarray, R: np.ndarray, W: np.ndarray, k: int, window: int, vs: np.ndarray,
                us: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window sums A_k, B_k, C_k (module docstring) at the pixels (vs, us).

    Each term is weighted by W (0 on dark-sky left pixels: no texture there).
    Only the bounding box of the pixels plus half a window is filtered (the
    pixels of one disparity level are one patch of the target), and the
    right image is shifted by indexing with edge replication.
    """
    h, (rows, cols) = window // 2, L.shape
    r0, r1 = max(int(vs.min()) - h, 0), min(int(vs.max()) + h + 1, rows)
    c0, c1 = max(int(us.min()) - h, 0), min(int(us.max()) + h + 1, cols)
    band = R[r0:r1]
    u = np.arange(c0, c1)
    Rk = band[:, np.clip(u - k, 0, cols - 1)]
    e = L[r0:r1, c0:c1] - Rk
    D = Rk - band[:, np.clip(u - k - 1, 0, cols - 1)]
    Wb = W[r0:r1, c0:c1]
    We, WD = Wb * e, Wb * D
    box = (window, window)
    kw = dict(normalize=False, borderType=cv2.BORDER_REPLICATE)
    # zero-mean SSD: the two cameras' brightness may differ by an offset
    # (specular MLI); the correction keeps the cost quadratic in f
    sums = [cv2.boxFilter(x, -1, box, **kw)[vs - r0, us - c0].astype(float)
            for x in (We * e, We * D, WD * D, We, WD, Wb)]
    A, B, C, Se, SD, n = sums
    n = np.maximum(n, 1.0)
    return A - Se * Se / n, B - Se * SD / n, C - SD * SD / n


def window_ssd(left: np.ndarray, right: np.ndarray, disp: np.ndarray, window: int,
               sigma: float = 1.0, dark: int = 0) -> np.ndarray:
    """Window SSD ``Q(c, disp(c))`` at each pixel's own (non-integer) disparity.

    Parameters
    ----------
    left, right : (H, W) uint8 or float ndarray
        Rectified grey images (left = reference).
    disp : (H, W) float ndarray
        Disparity [px] per left pixel; pixels with ``disp <= 0`` get NaN.
    window : int
        Window side [px], odd.
    sigma : float
        Gaussian pre-smoothing [px] (0: none).
    dark : int
        Left pixels darker than this grey level are left out of the sums.

    Returns
    -------
    (H, W) float64 ndarray
        Sum of squared grey differences over the window [grey^2]; NaN where invalid.
    """
    L, R = _smooth(left, sigma), _smooth(right, sigma)
    Wt = (left >= dark).astype(np.float32)
    disp = np.asarray(disp, float)
    out = np.full(disp.shape, np.nan)
    v, u = np.nonzero(disp > 0)
    d = disp[v, u]
    k = np.floor(d).astype(int)
    for level in np.unique(k):
        sel = k == level
        vs, us = v[sel], u[sel]
        a, b, c = _level_sums(L, R, Wt, int(level), window, vs, us)
        f = d[sel] - level
        out[vs, us] = a + 2.0 * f * b + f * f * c
    return out


def locked_share(disp: np.ndarray, lock_window: int = LOCK_WINDOW) -> np.ndarray:
    """Share of BM's disparities within 1/16 px of a whole pixel, per neighbourhood.

    Parameters
    ----------
    disp : (H, W) float ndarray
        BM disparity [px] (multiples of 1/16), 0 where invalid.
    lock_window : int
        Side of the square neighbourhood [px].

    Returns
    -------
    (H, W) float64 ndarray
        Locked valid pixels / valid pixels in the neighbourhood (0 where none
        is valid); about 3/16 where BM's fractions are uniform.
    """
    disp = np.asarray(disp, np.float64)
    valid = disp > 0
    frac = np.abs(disp - np.round(disp))
    locked = (valid & (frac <= _LOCK_TOL)).astype(np.float64)
    box = dict(ksize=(lock_window, lock_window), normalize=False, borderType=cv2.BORDER_CONSTANT)
    n = cv2.boxFilter(valid.astype(np.float64), -1, **box)
    return cv2.boxFilter(locked, -1, **box) / np.maximum(n, 1.0)


def locked_share_at(disp: np.ndarray, v: np.ndarray, u: np.ndarray, lock_window: int = LOCK_WINDOW) -> np.ndarray:
    """:func:`locked_share` at the pixels ``(v, u)`` only, to the last bit.

    Parameters
    ----------
    disp : (H, W) float ndarray
        BM disparity [px] (multiples of 1/16), 0 where invalid.
    v, u : (n,) int ndarray
        Rows and columns of the pixels.
    lock_window : int
        Side of the square neighbourhood [px].

    Returns
    -------
    (n,) float64 ndarray
        ``locked_share(disp, lock_window)[v, u]``.
    """
    # The counts are integers, so integral images over the pixels' bounding box
    # (plus half a neighbourhood; outside the image counts as invalid, as
    # BORDER_CONSTANT does) give the box filters' sums exactly, at a fraction
    # of the cost of two full-frame 129 x 129 filters.
    h, (rows, cols) = lock_window // 2, disp.shape
    r0, r1 = max(int(v.min()) - h, 0), min(int(v.max()) + h + 1, rows)
    c0, c1 = max(int(u.min()) - h, 0), min(int(u.max()) + h + 1, cols)
    sub = disp[r0:r1, c0:c1]
    if sub.dtype != np.float32:
        sub = np.asarray(sub, np.float64)
    valid = sub > 0
    # On BM's float32 map x - round(x) is exact in float32 (Sterbenz for |x| >= 0.5, x itself
    # below), and the tolerance is compared in float64 as locked_share does: the same mask,
    # without the float64 copy and rounding of the box (2.1 -> 0.3 ms on a 420 x 440 box).
    frac = sub - np.round(sub)
    locked = valid & (np.abs(frac, out=frac) <= np.float64(_LOCK_TOL))
    y0, y1 = np.maximum(v - h, r0) - r0, np.minimum(v + h + 1, r1) - r0
    x0, x1 = np.maximum(u - h, c0) - c0, np.minimum(u + h + 1, c1) - c0

    def box(mask: np.ndarray) -> np.ndarray:
        s = cv2.integral(mask.view(np.uint8))  # (rows + 1, cols + 1) int32
        return (s[y1, x1] - s[y0, x1] - s[y1, x0] + s[y0, x0]).astype(np.float64)

    return box(locked) / np.maximum(box(valid), 1.0)


def refine_disparity(left: np.ndarray, right: np.ndarray, disp: np.ndarray, window: int,
                     sigma: float = 1.0, max_dev: float = 1.0, dark: int = 0,
                     pixels: tuple[np.ndarray, np.ndarray] | None = None,
                     gate: tuple[int, float, float] | None = (LOCK_WINDOW, LOCK_FRACTION, MIN_GAIN)) -> np.ndarray:
    """Continuous window-SSD minimum within +-``max_dev`` of StereoBM's disparity.

    Parameters
    ----------
    left, right : (H, W) uint8 ndarray
        Rectified grey images (left = reference G0), the pair BM matched.
    disp : (H, W) float32 ndarray
        BM disparity [px], 0 where invalid (left untouched there).
    window : int
        Window side 2 N + 1 [px], odd (BM's, so the cost is BM's window).
    sigma : float
        Gaussian pre-smoothing of both images [px] (0: none).
    dark : int
        Left pixels darker than this grey level (sky) are left out of the
        window sums (the dark-sky gate of :mod:`stereo`, inside the window).
    max_dev : float
        Largest change of a disparity [px] (BM's whole-pixel search is
        trusted to +-1 px; LR check and median filter already ran).
    pixels : (rows, cols) of int ndarrays, optional
        Refine only these pixels (e.g. the ones kept after thinning: the
        cost is the gathering of the window sums, per pixel); default all
        pixels with a disparity.
    gate : (lock_window, lock_fraction, min_gain), optional
        Where refinement applies (module docstring): neighbourhood side [px],
        least share of whole-pixel BM values, least relative SSD drop. None
        refines every pixel whose SSD drops at all.

    Returns
    -------
    (H, W) float32 ndarray
        Refined disparity [px]: the exact minimiser of the linearly
        interpolated window SSD where that lowers the SSD at BM's value,
        BM's value elsewhere; 0 where ``disp`` was 0.
    """
    disp = np.asarray(disp, np.float32)
    out = disp.copy()
    if pixels is None:
        v, u = np.nonzero(disp > 0)
    else:
        v, u = (np.asarray(a, dtype=np.intp) for a in pixels)
        inside = disp[v, u] > 0
        v, u = v[inside], u[inside]
    min_gain = 0.0
    if gate is not None and u.size:
        # only pixel-locked regions are refined: select them before the costly window sums
        lock_window, lock_fraction, min_gain = gate
        locked = locked_share_at(disp, v, u, int(lock_window)) >= lock_fraction
        v, u = v[locked], u[locked]
    if u.size == 0:
        return out
    L, R, Wt = _band(left, right, sigma, dark, (int(v.min()) - window // 2, int(v.max()) + window // 2 + 1))
    d0 = disp[v, u].astype(float)
    lo, hi = d0 - max_dev, d0 + max_dev
    k0 = np.floor(d0).astype(int)
    cost0 = np.full(u.size, np.inf)
    best_cost = np.full(u.size, np.inf)
    best_d = d0.copy()
    for level in range(int(np.floor(lo.min())), int(np.floor(hi.max())) + 1):
        # pixels whose +-max_dev interval overlaps [level, level + 1]
        sel = np.nonzero((hi >= level) & (lo <= level + 1))[0]
        if sel.size == 0:
            continue
        a, b, c = _level_sums(L, R, Wt, level, window, v[sel], u[sel])
        f_lo = np.maximum(lo[sel] - level, 0.0)
        f_hi = np.minimum(hi[sel] - level, 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(c > 0, -b / c, 0.0)
        f = np.clip(f, f_lo, f_hi)
        q = a + 2.0 * f * b + f * f * c
        better = q < best_cost[sel]
        best_cost[sel[better]] = q[better]
        best_d[sel[better]] = level + f[better]
        at0 = k0[sel] == level  # the cost at BM's own value, same formula
        f0 = d0[sel[at0]] - level
        cost0[sel[at0]] = a[at0] + 2.0 * f0 * b[at0] + f0 * f0 * c[at0]
    keep = (best_cost < cost0) & (best_cost <= (1.0 - min_gain) * cost0)
    out[v[keep], u[keep]] = best_d[keep]
    return out
