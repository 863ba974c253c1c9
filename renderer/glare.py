"""The Sun in or near the field of view: its disk and its glare.

A camera looking close to the Sun sees two things the target's shading does
not give (issue 11, lighting):

* the **disk**, angular radius 0.267 deg, of radiance ``pi / Omega_sun`` ~
  4.6e4 times that of a white Lambertian face lit head-on (the Sun's
  radiance against the face's ``E / pi``): saturated at any exposure, unless
  the target hides it;
* **glare** (bloom, stray light) from scatter in the optics, here the
  inverse-square wing of a point-spread function,
  ``L(rho) = sun_bloom * (1 deg / rho)^2`` at angle ``rho`` from the Sun's
  centre, added over the whole image (the target too), while the Sun is in
  view or up to ``flare_deg`` outside the field, where the sunshade cuts it
  off, weighted ``(1 - theta_out / flare_deg)^2`` by the Sun's angle
  ``theta_out`` outside the field.

Both cameras see the Sun at the same pixel (a direction at infinity:
disparity 0); each hides it behind its own view of the target.
"""

from __future__ import annotations

import numpy as np

from rpo.renderer.lighting import Lighting

__all__ = ["SUN_DISK_RADIANCE", "SUN_RADIUS", "add_sun", "outside_field", "pixel_rays"]

SUN_RADIUS = np.radians(0.2666)  # angular radius of the Sun at 1 au [rad]
SUN_DISK_RADIANCE = np.pi / (2.0 * np.pi * (1.0 - np.cos(SUN_RADIUS)))  # pi / Omega_sun ~ 4.6e4
_ONE_DEG = np.radians(1.0)


def outside_field(sun_cam: np.ndarray, rig) -> float:
    """Angle of a direction outside the camera's field of view [rad].

    Parameters
    ----------
    sun_cam : (3,) ndarray
        Unit direction toward the Sun in the camera frame (x right, y down,
        z boresight).
    rig : StereoRig
        Image size and focal lengths [px].

    Returns
    -------
    float
        0 inside the field; else how far the direction lies beyond the
        nearer image edge (horizontal or vertical); ``inf`` behind the camera.
    """
    x, y, z = (float(c) for c in sun_cam)
    if z <= 0:
        return float("inf")
    half_x = np.arctan(0.5 * rig.width / rig.fx)
    half_y = np.arctan(0.5 * rig.height / rig.fy)
    return float(max(0.0, np.arctan2(abs(x), z) - half_x, np.arctan2(abs(y), z) - half_y))


def pixel_rays(rig) -> np.ndarray:
    """(H, W, 3) unit rays of the pixel centres in the camera frame."""
    u = (np.arange(rig.width) - rig.cx) / rig.fx
    v = (np.arange(rig.height) - rig.cy) / rig.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((rig.height, 1))), axis=-1)
    return (rays / np.linalg.norm(rays, axis=-1, keepdims=True)).astype(np.float32)


def add_sun(radiance: np.ndarray, target: np.ndarray, sun_cam: np.ndarray, rig, lighting: Lighting,
            rays: np.ndarray | None = None) -> bool:
    """Add the Sun's disk and glare to one camera's radiance, in place.

    Parameters
    ----------
    radiance : (H, W) float32 ndarray
        Relative radiance of the picture; modified.
    target : (H, W) bool ndarray
        The target's pixels (they hide the disk).
    sun_cam : (3,) ndarray
        Unit direction toward the Sun in this camera's frame.
    rig : StereoRig
        Camera geometry.
    lighting : Lighting
        ``sun_bloom`` and ``flare_deg``.
    rays : (H, W, 3) ndarray, optional
        Pixel rays (cached by the caller); computed if None.

    Returns
    -------
    bool
        The Sun's direction lies in the field of view.
    """
    out = outside_field(sun_cam, rig)
    flare = np.radians(lighting.flare_deg)
    if out > 0 and out >= flare:
        return False
    rays = pixel_rays(rig) if rays is None else rays
    # the angle from the chord |ray - sun|: exact, and precise near the Sun (arccos is not)
    chord = np.linalg.norm(rays - np.asarray(sun_cam, np.float32), axis=-1)
    rho = 2.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))
    disk = rho <= SUN_RADIUS
    if (disk & target).sum() >= max(disk.sum(), 1):
        return out == 0  # the target hides the whole disk: no direct light into the optics
    weight = (1.0 - out / flare) ** 2 if out > 0 else 1.0
    glare = lighting.sun_bloom * weight * (_ONE_DEG / np.maximum(rho, SUN_RADIUS)) ** 2
    radiance += glare.astype(np.float32)
    radiance[disk & ~target] = SUN_DISK_RADIANCE
    return out == 0
