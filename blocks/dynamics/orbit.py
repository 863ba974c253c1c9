"""Translational motion about the Earth: gravity, orbit elements, Hill frame.

The accelerations are written on plain Python floats, not numpy arrays: they
are called four times per RK4 step inside the FMU's 0.1 s step, and on
3-vectors a numpy call costs ~1 µs against ~30 ns for a float operation
(measured: 35 µs for a full RK4 step of the 29-element state this way).
The one-off conversions at start-up (elements, Hill frame) use numpy.

References
----------
Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed.,
§2.5 (elements to state), §8.6.1 (J2 acceleration); Battin, *An Introduction
to the Mathematics and Methods of Astrodynamics*, §8.4 (Encke's method:
differencing two nearby gravity vectors without cancellation).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.constants import J2, MU, R_E


def gravity(x: float, y: float, z: float, j2_on: bool) -> tuple[float, float, float]:
    """Gravitational acceleration at a point, two-body plus optional J2.

    Parameters
    ----------
    x, y, z : float
        Position in {I} [m], {I}'s Z axis along the Earth's spin axis.
    j2_on : bool
        Add the J2 (oblateness) term.

    Returns
    -------
    tuple of 3 float
        Acceleration in {I} [m/s^2].
    """
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    k = -MU / (r2 * r)
    ax, ay, az = k * x, k * y, k * z
    if j2_on:
        jx, jy, jz = j2_acceleration(x, y, z)
        ax, ay, az = ax + jx, ay + jy, az + jz
    return ax, ay, az


def j2_acceleration(x: float, y: float, z: float) -> tuple[float, float, float]:
    """J2 perturbing acceleration in {I} [m/s^2] at position ``(x, y, z)`` in {I} [m]."""
    r2 = x * x + y * y + z * z
    k = -1.5 * J2 * MU * R_E * R_E / (r2 * r2 * math.sqrt(r2))
    f = 5.0 * z * z / r2
    return k * x * (1.0 - f), k * y * (1.0 - f), k * z * (3.0 - f)


def differential_gravity(rT: tuple[float, float, float], dr: tuple[float, float, float],
                         j2_on: bool) -> tuple[float, float, float]:
    """Gravity at the chaser minus gravity at the target, without cancellation.

    Parameters
    ----------
    rT : tuple of 3 float
        Target position in {I} [m].
    dr : tuple of 3 float
        Chaser minus target position, ``r_C - r_T``, in {I} [m].
    j2_on : bool
        Include the J2 term.

    Returns
    -------
    tuple of 3 float
        ``g(r_C) - g(r_T)`` in {I} [m/s^2] (see :func:`gravity_pair`).
    """
    return gravity_pair(*rT, *dr, j2_on)[3:]


def gravity_pair(x: float, y: float, z: float, dx: float, dy: float, dz: float,
                 j2_on: bool) -> tuple[float, float, float, float, float, float]:
    """Gravity at the target and its difference at the chaser, in one pass.

    The two-body part of the difference, ``-mu (r_C/|r_C|^3 - r_T/|r_T|^3)``,
    is rewritten so no two nearly equal numbers are subtracted (Battin §8.4)::

        s = |r_C|^2 - |r_T|^2 = 2 r_T.dr + dr.dr
        1/|r_C|^3 - 1/|r_T|^3 = -s (r_T^2 + r_T r_C + r_C^2) / ((r_T + r_C) r_C^3 r_T^3)

    Differencing naively loses ~eps*|g| = 2e-15 m/s^2 against a differential
    of ~4e-5 m/s^2 at 18 m; small, but this form costs nothing more. The J2
    part is differenced directly: |a_J2| ~ 1e-2 m/s^2, so the rounding error
    (~3e-18 m/s^2) is 1e-11 of its 18 m differential (~1.5e-7 m/s^2).

    Parameters
    ----------
    x, y, z : float
        Target position in {I} [m].
    dx, dy, dz : float
        Chaser minus target position, ``r_C - r_T``, in {I} [m].
    j2_on : bool
        Include the J2 term.

    Returns
    -------
    tuple of 6 float
        ``g(r_T)`` then ``g(r_C) - g(r_T)``, in {I} [m/s^2].
    """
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
    if not j2_on:
        return k * x, k * y, k * z, gx, gy, gz
    bx, by, bz = j2_acceleration(x, y, z)
    ax, ay, az = j2_acceleration(x + dx, y + dy, z + dz)
    return (k * x + bx, k * y + by, k * z + bz,
            gx + (ax - bx), gy + (ay - by), gz + (az - bz))


def elements_to_inertial(a: float, ecc: float, inc: float, raan: float, argp: float,
                         arg_lat: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity in {I} from classical orbit elements.

    Parameters
    ----------
    a : float
        Semi-major axis [m].
    ecc : float
        Eccentricity [1], ``0 <= ecc < 1``.
    inc, raan, argp : float
        Inclination, right ascension of the ascending node, argument of
        perigee [rad] (``argp`` is irrelevant for ``ecc = 0``).
    arg_lat : float
        Argument of latitude ``u = argp + true anomaly`` [rad].

    Returns
    -------
    r_I, v_I : (3,) ndarray
        Position [m] and velocity [m/s] in {I}.
    """
    p = a * (1.0 - ecc * ecc)
    nu = arg_lat - argp
    r = p / (1.0 + ecc * math.cos(nu))
    vr = math.sqrt(MU / p) * ecc * math.sin(nu)
    vt = math.sqrt(MU / p) * (1.0 + ecc * math.cos(nu))
    # Rz(raan) Rx(inc) Rz(u) maps the radial/transverse/normal triad to {I}
    D_IH = Rotation.from_euler("ZXZ", [raan, inc, arg_lat]).as_matrix()
    return D_IH @ np.array([r, 0.0, 0.0]), D_IH @ np.array([vr, vt, 0.0])


def hill_frame(r_I: tuple, v_I: tuple, a_pert_I: tuple) -> tuple[tuple, tuple]:
    """Hill-frame attitude and angular velocity of an orbit.

    {H}: X along ``r`` (radial out), Z along ``r x v`` (orbit normal),
    Y = Z x X (along-track). Its angular velocity relative to {I} is
    ``omega_IH_H = [r a_z / h, 0, h / r^2]`` with ``h = |r x v|`` and ``a_z``
    the perturbing acceleration along the orbit normal: ``dX/dt`` has no Z
    part (so no Y rotation), and only ``a_z`` tilts the orbit plane
    (``dh/dt = r x a``). Zero ``a_z`` (two-body) leaves ``[0, 0, h/r^2]``.

    Parameters
    ----------
    r_I, v_I : sequence of 3 float
        Position [m] and velocity [m/s] of the frame origin in {I}.
    a_pert_I : sequence of 3 float
        Non-Keplerian acceleration of the origin in {I} [m/s^2].

    Returns
    -------
    D_HI : tuple of 9 float
        Rotation {I} -> {H}, row-major (rows are the Hill axes in {I}).
    omega_IH_H : tuple of 3 float
        Angular velocity of {H} relative to {I}, in {H} [rad/s].
    """
    x, y, z = r_I
    vx, vy, vz = v_I
    hx, hy, hz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    r = math.sqrt(x * x + y * y + z * z)
    h = math.sqrt(hx * hx + hy * hy + hz * hz)
    ax, ay, az = x / r, y / r, z / r
    nx, ny, nz = hx / h, hy / h, hz / h
    D_HI = (ax, ay, az, ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax, nx, ny, nz)
    a_n = a_pert_I[0] * nx + a_pert_I[1] * ny + a_pert_I[2] * nz
    return D_HI, (r * a_n / h, 0.0, h / (r * r))


def hill_to_inertial(r_TC_H: np.ndarray, v_TC_H: np.ndarray, D_HI: np.ndarray,
                     omega_IH_H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative state from {H} (Hill-frame derivative) to {I} (inertial derivative).

    Transport theorem: ``dr/dt|_I = dr/dt|_H + omega_IH x r``.

    Parameters
    ----------
    r_TC_H, v_TC_H : (3,) ndarray
        Target->chaser position [m] and its Hill-frame derivative [m/s], in {H}.
    D_HI : (3, 3) ndarray
        Rotation {I} -> {H}.
    omega_IH_H : (3,) ndarray
        Angular velocity of {H} relative to {I}, in {H} [rad/s].

    Returns
    -------
    dr_I, dv_I : (3,) ndarray
        ``r_C - r_T`` [m] and its inertial derivative [m/s], in {I}.
    """
    return D_HI.T @ r_TC_H, D_HI.T @ (v_TC_H + np.cross(omega_IH_H, r_TC_H))
