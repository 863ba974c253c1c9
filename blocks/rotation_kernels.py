"""Scalar quaternion kernels on plain floats: the one copy of each formula.

Same convention as :mod:`rpo.blocks.frames` (scalar-last ``[x, y, z, w]``,
``v_A = D_AB v_B``, scipy's ``Rotation`` as the reference) and tested
against scipy element by element (``tests/blocks/test_rotation_kernels.py``).
They exist because a scipy ``Rotation`` call costs 10-50 µs on the target
machines (``compose`` 35 µs, ``quat`` 48 µs) while the dynamics integrator has
~100 µs for a whole 0.1 s step. :mod:`rpo.blocks.frames` wraps them for ndarray
callers; the integrator's hot loop calls them directly on tuples.
"""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]


def quat_rate(q: Quat, w: Vec) -> Quat:
    """``dq_AB/dt`` for {A} turning at ``w`` (omega of {A} rel. {B}, in {A}) [1/s].

    The same formula as :func:`rpo.blocks.frames.quat_rate`, on floats.
    """
    x, y, z, s = q
    wx, wy, wz = w
    return (0.5 * (-s * wx + y * wz - z * wy),
            0.5 * (-s * wy + z * wx - x * wz),
            0.5 * (-s * wz + x * wy - y * wx),
            0.5 * (x * wx + y * wy + z * wz))


def dcm_rows(q: Quat) -> tuple[float, ...]:
    """``D_AB`` of a unit quaternion ``q_AB`` as 9 floats, row-major."""
    x, y, z, s = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    sx, sy, sz = s * x, s * y, s * z
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - sz), 2.0 * (xz + sy),
            2.0 * (xy + sz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - sx),
            2.0 * (xz - sy), 2.0 * (yz + sx), 1.0 - 2.0 * (xx + yy))


def mat_vec(D: tuple[float, ...], v: Vec) -> Vec:
    """``D v`` for a row-major 3x3 ``D`` (9 floats)."""
    a, b, c = v
    return (D[0] * a + D[1] * b + D[2] * c,
            D[3] * a + D[4] * b + D[5] * c,
            D[6] * a + D[7] * b + D[8] * c)


def mat_t_vec(D: tuple[float, ...], v: Vec) -> Vec:
    """``D^T v`` for a row-major 3x3 ``D`` (9 floats)."""
    a, b, c = v
    return (D[0] * a + D[3] * b + D[6] * c,
            D[1] * a + D[4] * b + D[7] * c,
            D[2] * a + D[5] * b + D[8] * c)


def compose(q_AB: Quat, q_BC: Quat) -> Quat:
    """``q_AC = q_AB (x) q_BC`` (Hamilton product), i.e. ``D_AC = D_AB D_BC``; ``w >= 0``."""
    ax, ay, az, aw = q_AB
    bx, by, bz, bw = q_BC
    x = aw * bx + bw * ax + ay * bz - az * by
    y = aw * by + bw * ay + az * bx - ax * bz
    z = aw * bz + bw * az + ax * by - ay * bx
    w = aw * bw - ax * bx - ay * by - az * bz
    return canonical((x, y, z, w))


def compose_inv(q_AB: Quat, q_CB: Quat) -> Quat:
    """``q_AC = q_AB (x) q_CB^-1``, i.e. ``D_AC = D_AB D_CB^T``; ``w >= 0``."""
    return compose(q_AB, (-q_CB[0], -q_CB[1], -q_CB[2], q_CB[3]))


def quat_from_rows(D: tuple[float, ...]) -> Quat:
    """Unit quaternion ``q_AB`` (``w >= 0``) of a row-major ``D_AB`` (Shepperd's method).

    The largest of ``w, x, y, z`` is taken from the diagonal so the division
    is never by a small number.
    """
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = D
    tr = m00 + m11 + m22
    best = max(tr, m00, m11, m22)
    if best == tr:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif best == m00:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif best == m11:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    return canonical(q)


def canonical(q: Quat) -> Quat:
    """Normalised quaternion with ``w >= 0`` (as :func:`rpo.blocks.frames.canonical`)."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    return (x / n, y / n, z / n, w / n)
