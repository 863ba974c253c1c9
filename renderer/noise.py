"""The surface texture's noise: hashed value noise and its fBm, on arrays of points.

The shader reads this texture baked per face (:mod:`rpo.renderer.texture`),
so it is evaluated once per target, in numpy: a numba kernel for it cost
about 3 s of compilation with an empty cache, for a bake of about 1 s.
The arithmetic is the per-pixel kernel's of before, operation for operation
(the same hash, smoothstep weights and Quilez's analytic gradient).
"""

from __future__ import annotations

import numpy as np

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_PX = np.uint64(0x8CB92BA72F3D8DD7)
_PY = np.uint64(0xD6E8FEB86659FD93)
_PZ = np.uint64(0xCA5A826395121157)
_INV53 = 1.0 / 9007199254740992.0
_OFFSET = 1 << 20  # keeps lattice coordinates positive before the unsigned hash


def _corner(hx: np.ndarray, hy: np.ndarray, hz: np.ndarray, salt: np.uint64) -> np.ndarray:
    # one-multiply finaliser: enough decorrelation for a texture, 3x cheaper than splitmix
    h = (hx ^ hy ^ hz ^ salt) * _M1
    h ^= h >> np.uint64(31)
    h *= _M2
    return 2.0 * ((h >> np.uint64(11)).astype(np.int64) * _INV53) - 1.0


def value_noise(x: np.ndarray, y: np.ndarray, z: np.ndarray, salt: int) -> tuple[np.ndarray, ...]:
    """Value noise in [-1, 1] and its gradient at the points ``(x, y, z)``.

    Parameters
    ----------
    x, y, z : (N,) float64 ndarray
        Coordinates in lattice units.
    salt : int
        Selects an independent lattice (>= 0).

    Returns
    -------
    val, gx, gy, gz : (N,) float64 ndarray
        Trilinear interpolation of hashed lattice values with smoothstep
        weights, and its analytic gradient (Quilez's expansion).
    """
    salt = np.uint64(salt)
    f0 = [np.floor(c) for c in (x, y, z)]
    (ix, iy, iz) = [(c.astype(np.int64) + _OFFSET).astype(np.uint64) for c in f0]
    fx, fy, fz = x - f0[0], y - f0[1], z - f0[2]
    u, v, w = (t * t * (3.0 - 2.0 * t) for t in (fx, fy, fz))
    du, dv, dw = (6.0 * t * (1.0 - t) for t in (fx, fy, fz))
    one = np.uint64(1)
    with np.errstate(over="ignore"):  # the hash wraps modulo 2**64 on purpose
        x0, x1 = ix * _PX, (ix + one) * _PX
        y0, y1 = iy * _PY, (iy + one) * _PY
        z0, z1 = iz * _PZ, (iz + one) * _PZ
        a, b, c, d = (_corner(p, q, z0, salt) for p, q in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)))
        e, f, g, h = (_corner(p, q, z1, salt) for p, q in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)))
    k1, k2, k3 = b - a, c - a, e - a
    k4 = a - b - c + d
    k5 = a - c - e + g
    k6 = a - b - e + f
    k7 = -a + b + c - d + e - f - g + h
    val = a + k1 * u + k2 * v + k3 * w + k4 * u * v + k5 * v * w + k6 * w * u + k7 * u * v * w
    gx = du * (k1 + k4 * v + k6 * w + k7 * v * w)
    gy = dv * (k2 + k5 * w + k4 * u + k7 * w * u)
    gz = dw * (k3 + k6 * u + k5 * v + k7 * u * v)
    return val, gx, gy, gz


def fbm(p: np.ndarray, freq: float, octaves: int, salt: int) -> tuple[np.ndarray, np.ndarray]:
    """Fractal sum of :func:`value_noise` at the points ``p``.

    Parameters
    ----------
    p : (N, 3) float64 ndarray
        Points in {T} [m].
    freq : float
        Frequency of the first octave [1/m]; each octave doubles it, at half the amplitude.
    octaves : int
        Number of octaves; octave ``o`` uses the lattice ``salt + o``.
    salt : int
        Lattice of the first octave.

    Returns
    -------
    val : (N,) float64 ndarray
        The sum, within +-(2 - 2**(1 - octaves)).
    grad : (N, 3) float64 ndarray
        Its gradient in units of 1/``freq``.
    """
    val = np.zeros(len(p))
    grad = np.zeros((len(p), 3))
    amp, f = 1.0, freq
    for o in range(octaves):
        n, nx, ny, nz = value_noise(p[:, 0] * f, p[:, 1] * f, p[:, 2] * f, salt + o)
        val += amp * n
        s = amp * f / freq
        grad[:, 0] += s * nx
        grad[:, 1] += s * ny
        grad[:, 2] += s * nz
        amp *= 0.5
        f *= 2.0
    return val, grad
