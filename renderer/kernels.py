"""numba kernels of the renderer: G-buffer and shadow lookup, shading, texture lookup, sensor.

The rasteriser is in :mod:`rpo.renderer.raster_kernels`. Self-contained on
purpose (imports only ``math``, ``numpy`` and ``numba``): :mod:`rpo.renderer._jit`
copies this file to a stable path in the user cache and imports it from there,
so numba's on-disk cache survives FMU extraction to a fresh temporary folder on
every run (numba keys its cache on the source path).

Written by hand because no pip-installable CPU rasteriser exists that needs no
system OpenGL; see ``docs/renderer.md`` for the comparison with embree rays.
"""

import math

import numpy as np
from numba import njit, parallel_chunksize, prange

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLD = np.uint64(0x9E3779B97F4A7C15)
_PX = np.uint64(0x8CB92BA72F3D8DD7)
_PY = np.uint64(0xD6E8FEB86659FD93)
_PZ = np.uint64(0xCA5A826395121157)


@njit(cache=True, inline="always")
def _mix(x):
    # splitmix64 finaliser: a good 64-bit hash in 3 multiplies
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return x ^ (x >> np.uint64(31))


#: Units of the baked texels (int16): |fBm| <= 1.75 (amplitudes 1 + 1/2 + 1/4), and each gradient
#: component <= 3 per octave (smoothstep slope 1.5 times a corner difference <= 2), 9 in all, so the
#: tangential gradient is below 9 sqrt(3) < 16. Steps of 6e-5 and 5e-4: far below the bilinear error.
TEXEL_VALUE = 2.0 / 32767.0
TEXEL_GRADIENT = 16.0 / 32767.0


@njit(cache=True, inline="always")
def _texel(p0, p1, p2, charts, ch, texels):
    """The baked fBm at a point of chart ``ch``: value and tangential gradient in {T}, bilinear.

    ``texels`` (N, 3) int16 in units of :data:`TEXEL_VALUE` and :data:`TEXEL_GRADIENT`:
    6 bytes a texel, as the lookups are bound by memory traffic, not arithmetic.
    """
    d0, d1, d2 = p0 - charts[ch, 0], p1 - charts[ch, 1], p2 - charts[ch, 2]
    s = (d0 * charts[ch, 3] + d1 * charts[ch, 4] + d2 * charts[ch, 5]) * charts[ch, 9]
    t = (d0 * charts[ch, 6] + d1 * charts[ch, 7] + d2 * charts[ch, 8]) * charts[ch, 9]
    nu, nv = int(charts[ch, 10]), int(charts[ch, 11])
    i, j = min(max(int(math.floor(s)), 0), nu - 2), min(max(int(math.floor(t)), 0), nv - 2)
    fs, ft = min(max(s - i, 0.0), 1.0), min(max(t - j, 0.0), 1.0)
    k = int(charts[ch, 12]) + j * nu + i
    w00, w10, w01, w11 = (1.0 - fs) * (1.0 - ft), fs * (1.0 - ft), (1.0 - fs) * ft, fs * ft
    a = w00 * texels[k, 0] + w10 * texels[k + 1, 0] + w01 * texels[k + nu, 0] + w11 * texels[k + nu + 1, 0]
    ga = w00 * texels[k, 1] + w10 * texels[k + 1, 1] + w01 * texels[k + nu, 1] + w11 * texels[k + nu + 1, 1]
    gb = w00 * texels[k, 2] + w10 * texels[k + 1, 2] + w01 * texels[k + nu, 2] + w11 * texels[k + nu + 1, 2]
    a, ga, gb = a * TEXEL_VALUE, ga * TEXEL_GRADIENT, gb * TEXEL_GRADIENT
    return (a, ga * charts[ch, 3] + gb * charts[ch, 6], ga * charts[ch, 4] + gb * charts[ch, 7],
            ga * charts[ch, 5] + gb * charts[ch, 8])


#: Solar-cell grid: cell pitch [1/m] (0.25 m cells) and bright-gap fraction of a pitch.
_GRID_FREQ = 4.0
_GRID_GAP = 0.08


@njit(cache=True, inline="always")
def _gap_int2(g, w):
    # Second antiderivative J of the gap indicator L(g) = [frac(g) < w] (period 1),
    # J(0) = 0, valid for g >= 0: one period integrates I(g) = floor(g) w + min(frac(g), w)
    # to k w + w - w^2 / 2.
    n = math.floor(g)
    f = g - n
    tail = 0.5 * f * f if f < w else 0.5 * w * w + w * (f - w)
    return w * n * (n - 1.0) * 0.5 + n * (w - 0.5 * w * w) + n * w * f + tail


@njit(cache=True, inline="always")
def _gap_int1(g, w):
    # first antiderivative I of the gap indicator, I(0) = 0
    n = math.floor(g)
    return n * w + min(g - n, w)


@njit(cache=True)
def gap_coverage(g, a, b, w):
    """Fraction of one pixel covered by the grid gaps ``frac(g) < w``.

    ``g`` is the grid coordinate at the pixel centre and ``a``, ``b`` its
    derivatives per pixel column and row: over the pixel square g spans a
    trapezoidal distribution (two boxes of widths |a| and |b| convolved), so
    the exact box-filtered (area-integrated) value is a second difference of
    the second antiderivative of the indicator. A point sample instead snaps
    every gap edge to whole pixels, and stereo then locks its disparities to
    integers (pixel locking: +-0.4 px, +-0.4 m at 20 m on the paddle).
    """
    g = g - math.floor(g)  # L is periodic: keep J's arguments small (precision)
    A, B = abs(a), abs(b)
    if A < B:
        A, B = B, A
    if A < 1e-9:
        return 1.0 if g < w else 0.0
    s = 0.5 * (A + B)  # the footprint's reach: no gap edge within it, a whole cell or a whole gap
    if w <= g - s and g + s <= 1.0:
        return 0.0
    if 0.0 <= g - s and g + s <= w:
        return 1.0
    h = math.ceil(0.5 * (A + B)) + 1.0  # whole periods (L is periodic): every argument >= 0
    if B < 1e-4 * A:  # one box: first difference of I
        return (_gap_int1(g + h + 0.5 * A, w) - _gap_int1(g + h - 0.5 * A, w)) / A
    d = 0.5 * (A - B)
    return (_gap_int2(g + h + s, w) - _gap_int2(g + h + d, w) - _gap_int2(g + h - d, w)
            + _gap_int2(g + h - s, w)) / (A * B)


def _chunked(kernel, rows):
    """``kernel`` with its parallel loop handed out in chunks of ``rows`` iterations."""
    def call(*args):
        with parallel_chunksize(rows):  # set here, not in the kernel: that would defeat numba's cache
            return kernel(*args)
    call.__doc__, call.__name__ = kernel.__doc__, kernel.__name__.lstrip("_")
    return call


#: Rows per chunk of a parallel row loop, each to whichever thread is free: by default each thread
#: gets one share, and the one holding the target shades while the other waits (or is descheduled).
_CHUNK = 8


@njit(cache=True, inline="always")
def _pixel_point_T(r, c, z, R_Tcam, o_T, fx, fy, cx, cy):
    """Point in {T} seen at pixel (row r, column c) at depth z (pinhole back-projection)."""
    xc, yc = (c - cx) * z / fx, (r - cy) * z / fy
    return (R_Tcam[0, 0] * xc + R_Tcam[0, 1] * yc + R_Tcam[0, 2] * z + o_T[0],
            R_Tcam[1, 0] * xc + R_Tcam[1, 1] * yc + R_Tcam[1, 2] * z + o_T[1],
            R_Tcam[2, 0] * xc + R_Tcam[2, 1] * yc + R_Tcam[2, 2] * z + o_T[2])


@njit(parallel=True, cache=True)
def _gbuffer(qbuf, fsrc, R_Tcam, o_T, intr, smap, L_T, s_par, depth, fbuf, lit):
    """The view's G-buffer in one pass: depth, face index, sun visibility (2x2 PCF).

    From the rasteriser's ``qbuf`` (1/z) and ``fsrc``; ``R_Tcam`` (3, 3), ``o_T``
    (3,) map camera coordinates to {T}; ``intr`` = (fx, fy, cx, cy); ``L_T``
    rows = light axes a, b, s (toward the sun) in {T}; ``s_par`` = (radius,
    texels per metre, bias [m]). Writes ``depth`` (``inf`` on the background),
    ``fbuf`` (copy of ``fsrc``) and ``lit`` in [0, 1].
    """
    (H, W), N = qbuf.shape, smap.shape[0]
    fx, fy, cx, cy = intr[0], intr[1], intr[2], intr[3]
    rad, tpm, bias = s_par[0], s_par[1], s_par[2]
    for r in prange(H):
        for c in range(W):
            f = fsrc[r, c]
            fbuf[r, c] = f
            if f < 0:
                depth[r, c] = np.inf
                lit[r, c] = 0.0
                continue
            z = 1.0 / qbuf[r, c]
            depth[r, c] = z
            p0, p1, p2 = _pixel_point_T(r, c, z, R_Tcam, o_T, fx, fy, cx, cy)
            sa = (L_T[0, 0] * p0 + L_T[0, 1] * p1 + L_T[0, 2] * p2 + rad) * tpm - 0.5
            sb = (L_T[1, 0] * p0 + L_T[1, 1] * p1 + L_T[1, 2] * p2 + rad) * tpm - 0.5
            hs = L_T[2, 0] * p0 + L_T[2, 1] * p1 + L_T[2, 2] * p2
            ja, jb = int(math.floor(sa)), int(math.floor(sb))
            acc = 0.0
            for di in range(2):
                for dj in range(2):
                    ii, jj = min(max(jb + di, 0), N - 1), min(max(ja + dj, 0), N - 1)
                    if hs + bias >= smap[ii, jj]:
                        acc += 0.25
            lit[r, c] = acc


@njit(parallel=True, cache=True, fastmath=True)
def _shade(depth, fbuf, lit, R_Tcam, o_T, intr, face_n, face_mat, table, tex, sun_T, ambient, out):
    """Relative radiance per pixel (MLI look), fixed-to-surface texture in {T}.

    Diffuse (albedo mottled by fBm of the {T} point) under sun and a uniform
    weak Earth-albedo term, plus a Phong lobe on a wrinkled normal (gradient
    of fBm), both in {T}; ``lit`` gates the sun terms (self-shadowing).
    ``table`` rows are :data:`rpo.renderer.materials.TABLE`; ``tex`` =
    (face_chart, charts, texels) of :func:`rpo.renderer.texture.bake`, the
    fBm baked per face. ``out`` (H, W) float32, 0 on the background.
    """
    face_chart, charts, texels = tex
    H, W = depth.shape
    fx, fy, cx, cy = intr[0], intr[1], intr[2], intr[3]
    s0, s1, s2 = sun_T[0], sun_T[1], sun_T[2]
    for r in prange(H):
        for c in range(W):
            f = fbuf[r, c]
            if f < 0:
                out[r, c] = 0.0
                continue
            z = depth[r, c]
            p0, p1, p2 = _pixel_point_T(r, c, z, R_Tcam, o_T, fx, fy, cx, cy)
            v0, v1, v2 = o_T[0] - p0, o_T[1] - p1, o_T[2] - p2
            vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            v0, v1, v2 = v0 / vn, v1 / vn, v2 / vn
            n0, n1, n2 = face_n[f, 0], face_n[f, 1], face_n[f, 2]
            if n0 * v0 + n1 * v1 + n2 * v2 < 0.0:  # seen from the back (open meshes): two-sided
                n0, n1, n2 = -n0, -n1, -n2
            m = face_mat[f]
            albedo, ks, shin, wrinkle, mottle = table[m, 0], table[m, 1], table[m, 2], table[m, 3], table[m, 4]
            # wrinkles: tilt the normal by the tangential part of an fBm gradient
            # one fBm serves both: its gradient wrinkles the normal, its value mottles the albedo
            # (baked per face, rpo.renderer.texture: 3 octaves of hashed noise per pixel cost 2/3 of shade)
            a, g0, g1, g2 = _texel(p0, p1, p2, charts, face_chart[f], texels)  # g: tangential already
            m0, m1, m2 = n0 - wrinkle * g0, n1 - wrinkle * g1, n2 - wrinkle * g2
            mn = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            m0, m1, m2 = m0 / mn, m1 / mn, m2 / mn
            alb = albedo * max(0.0, 1.0 + mottle * a)
            if m == 1:  # solar cells: bright cell gaps every 0.25 m in the paddle plane
                # area-integrated over the pixel (a sensor pixel integrates light): the
                # footprint of the pixel on the face plane is dp/dc, dp/dr of the ray-plane
                # intersection p = o + z D, D = R_Tcam (u, v, 1): dp = z (dD - (n.dD / n.D) D)
                D0 = R_Tcam[0, 0] * (c - cx) / fx + R_Tcam[0, 1] * (r - cy) / fy + R_Tcam[0, 2]
                D1 = R_Tcam[1, 0] * (c - cx) / fx + R_Tcam[1, 1] * (r - cy) / fy + R_Tcam[1, 2]
                D2 = R_Tcam[2, 0] * (c - cx) / fx + R_Tcam[2, 1] * (r - cy) / fy + R_Tcam[2, 2]
                nD = face_n[f, 0] * D0 + face_n[f, 1] * D1 + face_n[f, 2] * D2
                if abs(nD) < 1e-9:
                    nD = 1e-9
                kc = (face_n[f, 0] * R_Tcam[0, 0] + face_n[f, 1] * R_Tcam[1, 0] + face_n[f, 2] * R_Tcam[2, 0]) / nD
                kr = (face_n[f, 0] * R_Tcam[0, 1] + face_n[f, 1] * R_Tcam[1, 1] + face_n[f, 2] * R_Tcam[2, 1]) / nD
                sc, sr = _GRID_FREQ * z / fx, _GRID_FREQ * z / fy
                cov_x = gap_coverage(_GRID_FREQ * p0, sc * (R_Tcam[0, 0] - kc * D0), sr * (R_Tcam[0, 1] - kr * D0),
                                     _GRID_GAP)
                cov_z = gap_coverage(_GRID_FREQ * p2, sc * (R_Tcam[2, 0] - kc * D2), sr * (R_Tcam[2, 1] - kr * D2),
                                     _GRID_GAP)
                cov = cov_x + cov_z - cov_x * cov_z  # gaps of either family (independent)
                alb = alb + cov * (0.55 - alb)
            ndl_geo = n0 * s0 + n1 * s1 + n2 * s2
            ndl = m0 * s0 + m1 * s1 + m2 * s2
            sun = lit[r, c] if ndl_geo > 0.0 else 0.0
            rad = alb * (ambient + sun * max(ndl, 0.0))
            if ndl > 0.0 and sun > 0.0:
                r0 = 2.0 * ndl * m0 - s0
                r1 = 2.0 * ndl * m1 - s1
                r2 = 2.0 * ndl * m2 - s2
                rv = r0 * v0 + r1 * v1 + r2 * v2
                if rv > 0.0:
                    rad += sun * ks * rv ** shin
            out[r, c] = rad


@njit(parallel=True, cache=True, fastmath=True)
def _expose(radiance, gain, sigma, seed, frame, cam, img):
    """Sensor: ``DN = gain * radiance + N(0, sigma)``, rounded, clipped to 8 bit.

    The read noise is counter-based (splitmix64 hash of seed, frame, camera
    and pixel index), so every image is a pure function of its inputs,
    whatever the thread count. The Gaussian is approximated by the sum of
    four 16-bit uniforms of one hash (Irwin-Hall, unit variance after
    scaling, tails cut at 3.46 sigma): 4x cheaper than Box-Muller.
    """
    H, W = radiance.shape
    key = np.uint64(seed) * _GOLD ^ np.uint64(frame) * _PX ^ np.uint64(cam) * _PY
    for r in prange(H):
        for c in range(W):
            x = gain * radiance[r, c]
            if sigma > 0.0:
                h = _mix(key ^ np.uint64(r * W + c) * _PZ)
                acc = 0.0
                for _ in range(4):
                    acc += float(h & np.uint64(0xFFFF))
                    h >>= np.uint64(16)
                # sum of 4 U(0, 1): mean 2, variance 1/3
                x += sigma * 1.7320508075688772 * (acc * (1.0 / 65535.0) - 2.0)
            x = math.floor(x + 0.5)
            img[r, c] = np.uint8(min(max(x, 0.0), 255.0))


gbuffer = _chunked(_gbuffer, _CHUNK)
shade = _chunked(_shade, _CHUNK)
expose = _chunked(_expose, _CHUNK)
