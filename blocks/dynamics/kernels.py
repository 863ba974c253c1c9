"""The RK4 step of the 29-element state as one numba kernel, same bits.

Why: the pure-Python right-hand side (``propagator.derivative``, on floats)
runs four times a step and cost ~35 us of the block's ~100 us step; issue 13
asks for the dynamics within 1.5x Basilisk's time. This is the same
arithmetic, operation for operation and in the same order, compiled: without
``fastmath`` LLVM neither reassociates nor fuses multiply-adds, so every
state is the same double as the Python code's (``tests/blocks/dynamics/
test_kernels.py`` compares whole runs bit for bit). Keep the two in step:
a change to ``orbit.gravity_pair``, ``attitude.euler_rates``,
``rotation_kernels.quat_rate``/``dcm_rows`` or ``propagator`` belongs here too.

``prm`` layout: ``MU, J2, R_E, j2_on, 1/m_C``, then ``I_T``, ``I_T^-1``,
``I_C``, ``I_C^-1`` (9 each, row-major). The constants are passed, not
imported, because numba freezes a global's value into its disk cache.

Loaded through :func:`rpo.blocks.jit.load_kernels` (stable path, disk cache).
"""

import math

import numpy as np
from numba import njit

N_PRM = 41
I_T, I_T_INV, I_C, I_C_INV = 5, 14, 23, 32


@njit(cache=True)
def _j2(prm, x, y, z, out, o):
    """``orbit.j2_acceleration`` into ``out[o:o+3]``."""
    r2 = x * x + y * y + z * z
    k = -1.5 * prm[1] * prm[0] * prm[2] * prm[2] / (r2 * r2 * math.sqrt(r2))
    f = 5.0 * z * z / r2
    out[o], out[o + 1], out[o + 2] = k * x * (1.0 - f), k * y * (1.0 - f), k * z * (3.0 - f)


@njit(cache=True)
def _gravity_pair(prm, x, y, z, dx, dy, dz, g):
    """``orbit.gravity_pair`` into ``g[0:6]`` (``g[6:12]`` scratch)."""
    MU = prm[0]
    rt2 = x * x + y * y + z * z
    s = 2.0 * (x * dx + y * dy + z * dz) + dx * dx + dy * dy + dz * dz
    rc2 = rt2 + s
    rt = math.sqrt(rt2)
    rc = math.sqrt(rc2)
    rc3 = rc2 * rc
    rt3 = rt2 * rt
    k = -MU / rt3
    dinv3 = -s * (rt2 + rt * rc + rc2) / ((rt + rc) * rc3 * rt3)
    gx = -MU * (dx / rc3 + x * dinv3)
    gy = -MU * (dy / rc3 + y * dinv3)
    gz = -MU * (dz / rc3 + z * dinv3)
    if prm[3] == 0.0:
        g[0], g[1], g[2], g[3], g[4], g[5] = k * x, k * y, k * z, gx, gy, gz
        return
    _j2(prm, x, y, z, g, 6)
    _j2(prm, x + dx, y + dy, z + dz, g, 9)
    bx, by, bz, ax, ay, az = g[6], g[7], g[8], g[9], g[10], g[11]
    g[0], g[1], g[2] = k * x + bx, k * y + by, k * z + bz
    g[3], g[4], g[5] = gx + (ax - bx), gy + (ay - by), gz + (az - bz)


@njit(cache=True)
def _quat_rate(x, i, w, out):
    """``rotation_kernels.quat_rate`` of ``x[i:i+4]`` at rate ``x[w:w+3]`` into ``out[i:i+4]``."""
    qx, qy, qz, s = x[i], x[i + 1], x[i + 2], x[i + 3]
    wx, wy, wz = x[w], x[w + 1], x[w + 2]
    out[i] = 0.5 * (-s * wx + qy * wz - qz * wy)
    out[i + 1] = 0.5 * (-s * wy + qz * wx - qx * wz)
    out[i + 2] = 0.5 * (-s * wz + qx * wy - qy * wx)
    out[i + 3] = 0.5 * (qx * wx + qy * wy + qz * wz)


@njit(cache=True)
def _euler_rates(x, w, prm, i_I, i_inv, tau, h, out):
    """``attitude.euler_rates`` of the rate ``x[w:w+3]`` into ``out[w:w+3]``."""
    I, J = prm[i_I:i_I + 9], prm[i_inv:i_inv + 9]
    wx, wy, wz = x[w], x[w + 1], x[w + 2]
    Hx = I[0] * wx + I[1] * wy + I[2] * wz + h[0]
    Hy = I[3] * wx + I[4] * wy + I[5] * wz + h[1]
    Hz = I[6] * wx + I[7] * wy + I[8] * wz + h[2]
    mx = tau[0] - (wy * Hz - wz * Hy)
    my = tau[1] - (wz * Hx - wx * Hz)
    mz = tau[2] - (wx * Hy - wy * Hx)
    out[w] = J[0] * mx + J[1] * my + J[2] * mz
    out[w + 1] = J[3] * mx + J[4] * my + J[5] * mz
    out[w + 2] = J[6] * mx + J[7] * my + J[8] * mz


@njit(cache=True)
def derivative(x, prm, F, tau, out, g):
    """``propagator.derivative`` into ``out`` (29); ``g`` (12) is scratch."""
    _gravity_pair(prm, x[0], x[1], x[2], x[6], x[7], x[8], g)
    # thrust {C} -> {I}: D_CI^T F with D_CI = rotation_kernels.dcm_rows(q_CI)
    qx, qy, qz, s = x[19], x[20], x[21], x[22]
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    sx, sy, sz = s * qx, s * qy, s * qz
    D0, D1, D2 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - sz), 2.0 * (xz + sy)
    D3, D4, D5 = 2.0 * (xy + sz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - sx)
    D6, D7, D8 = 2.0 * (xz - sy), 2.0 * (yz + sx), 1.0 - 2.0 * (xx + yy)
    fx = D0 * F[0] + D3 * F[1] + D6 * F[2]
    fy = D1 * F[0] + D4 * F[1] + D7 * F[2]
    fz = D2 * F[0] + D5 * F[1] + D8 * F[2]
    k = prm[4]
    out[0], out[1], out[2], out[3], out[4], out[5] = x[3], x[4], x[5], g[0], g[1], g[2]
    out[6], out[7], out[8] = x[9], x[10], x[11]
    out[9], out[10], out[11] = g[3] + k * fx, g[4] + k * fy, g[5] + k * fz
    _quat_rate(x, 12, 16, out)
    zero = np.zeros(3)
    _euler_rates(x, 16, prm, I_T, I_T_INV, zero, zero, out)
    _quat_rate(x, 19, 23, out)
    _euler_rates(x, 23, prm, I_C, I_C_INV, tau, x[26:29], out)
    out[26], out[27], out[28] = -tau[0], -tau[1], -tau[2]


@njit(cache=True)
def rk4_step(x, h, prm, F, tau):
    """``propagator.rk4_step``: one RK4 step of ``h`` [s], quaternions renormalised.

    Parameters
    ----------
    x : (29,) ndarray
        State (``propagator`` layout).
    h : float
        Step [s].
    prm : (N_PRM,) ndarray
        Constants by the module's layout.
    F, tau : (3,) ndarray
        Thrust [N] and wheel torque [N m] in {C}, held.

    Returns
    -------
    (29,) ndarray
        The state after the step.
    """
    n = x.shape[0]
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    xs, g = np.empty(n), np.empty(12)
    derivative(x, prm, F, tau, k1, g)
    hh = 0.5 * h
    for i in range(n):
        xs[i] = x[i] + hh * k1[i]
    derivative(xs, prm, F, tau, k2, g)
    for i in range(n):
        xs[i] = x[i] + hh * k2[i]
    derivative(xs, prm, F, tau, k3, g)
    for i in range(n):
        xs[i] = x[i] + h * k3[i]
    derivative(xs, prm, F, tau, k4, g)
    h6 = h / 6.0
    y = np.empty(n)
    for i in range(n):
        y[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for i in (12, 19):
        q = math.sqrt(y[i] * y[i] + y[i + 1] * y[i + 1] + y[i + 2] * y[i + 2] + y[i + 3] * y[i + 3])
        y[i], y[i + 1], y[i + 2], y[i + 3] = y[i] / q, y[i + 1] / q, y[i + 2] / q, y[i + 3] / q
    return y


@njit(cache=True)
def _canonical(q, out, o):
    """``rotation_kernels.canonical`` of ``q`` (4) into ``out[o:o+4]``."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[3] < 0.0:
        n = -n
    out[o], out[o + 1], out[o + 2], out[o + 3] = q[0] / n, q[1] / n, q[2] / n, q[3] / n


@njit(cache=True)
def _dcm_rows(q):
    """``rotation_kernels.dcm_rows`` (row-major 9)."""
    x, y, z, s = q[0], q[1], q[2], q[3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    sx, sy, sz = s * x, s * y, s * z
    return np.array((1.0 - 2.0 * (yy + zz), 2.0 * (xy - sz), 2.0 * (xz + sy),
                     2.0 * (xy + sz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - sx),
                     2.0 * (xz - sy), 2.0 * (yz + sx), 1.0 - 2.0 * (xx + yy)))


@njit(cache=True)
def _mat_vec(D, v, out, o):
    """``rotation_kernels.mat_vec`` into ``out[o:o+3]``."""
    a, b, c = v[0], v[1], v[2]
    out[o] = D[0] * a + D[1] * b + D[2] * c
    out[o + 1] = D[3] * a + D[4] * b + D[5] * c
    out[o + 2] = D[6] * a + D[7] * b + D[8] * c


@njit(cache=True)
def _quat_from_rows(D, out, o):
    """``rotation_kernels.quat_from_rows`` (Shepperd) into ``out[o:o+4]``."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = D[0], D[1], D[2], D[3], D[4], D[5], D[6], D[7], D[8]
    tr = m00 + m11 + m22
    best = tr  # Python's max(): the first of equal maxima
    for m in (m00, m11, m22):
        if m > best:
            best = m
    q = np.empty(4)
    if best == tr:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0], q[1], q[2], q[3] = (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s
    elif best == m00:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q[0], q[1], q[2], q[3] = 0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s
    elif best == m11:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q[0], q[1], q[2], q[3] = (m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q[0], q[1], q[2], q[3] = (m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s
    _canonical(q, out, o)


@njit(cache=True)
def outputs(x, prm, sun_I, tail, out):
    """``DynamicsBlock._outputs``: the 52 output values in ``SPEC.outputs`` order into ``out``.

    ``tail`` (12) holds what stays in Python: the gyro sample, the wheel
    momenta, the applied force and torque; they are copied to ``out[40:52]``.
    """
    g = np.zeros(3)
    if prm[3] != 0.0:
        _j2(prm, x[0], x[1], x[2], g, 0)
    # orbit.hill_frame
    px, py, pz, vx, vy, vz = x[0], x[1], x[2], x[3], x[4], x[5]
    hx, hy, hz = py * vz - pz * vy, pz * vx - px * vz, px * vy - py * vx
    r = math.sqrt(px * px + py * py + pz * pz)
    h = math.sqrt(hx * hx + hy * hy + hz * hz)
    ax, ay, az = px / r, py / r, pz / r
    nx, ny, nz = hx / h, hy / h, hz / h
    D_HI = np.array((ax, ay, az, ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax, nx, ny, nz))
    a_n = g[0] * nx + g[1] * ny + g[2] * nz
    wx, wz = r * a_n / h, h / (r * r)
    D_CI = _dcm_rows(x[19:23])
    _mat_vec(D_HI, x[6:9], out, 0)
    _mat_vec(D_HI, x[9:12], out, 3)
    # Hill-frame derivative: subtract omega_IH x r (transport theorem)
    v0, v1, v2 = out[3], out[4], out[5]
    out[3], out[4], out[5] = v0 + wz * out[1], v1 - wz * out[0] + wx * out[2], v2 - wx * out[1]
    _mat_vec(D_CI, x[6:9], out, 6)
    out[6], out[7], out[8] = -out[6], -out[7], -out[8]
    _mat_vec(D_CI, x[9:12], out, 9)
    _canonical(x[12:16], out, 12)
    for i in range(16, 19):
        out[i] = x[i]
    _canonical(x[19:23], out, 19)
    for i in range(23, 26):
        out[i] = x[i]
    # rotation_kernels.compose_inv(q_TI, q_CI) = compose(q_TI, q_CI^-1)
    a0, a1, a2, aw = x[12], x[13], x[14], x[15]
    b0, b1, b2, bw = -x[19], -x[20], -x[21], x[22]
    q = np.array((aw * b0 + bw * a0 + a1 * b2 - a2 * b1, aw * b1 + bw * a1 + a2 * b0 - a0 * b2,
                  aw * b2 + bw * a2 + a0 * b1 - a1 * b0, aw * bw - a0 * b0 - a1 * b1 - a2 * b2))
    _canonical(q, out, 26)
    _quat_from_rows(D_HI, out, 30)
    _mat_vec(D_CI, sun_I, out, 34)
    _mat_vec(_dcm_rows(x[12:16]), sun_I, out, 37)
    for i in range(12):  # element by element: a slice assignment compiles numba's shape-error message
        out[40 + i] = tail[i]
