"""The Sun in or near the field: disk where its direction projects, glare, cut-off.

References: pinhole projection of the Sun's direction (``u = cx + fx x / z``),
the angle between each pixel's ray and the Sun computed with ``arctan2`` on
the pixel grid (independently of the module's chord formula), and the
field-of-view box from the focal length.
"""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.frames import IDENTITY_Q
from rpo.blocks.scene.rig import D_KC, StereoRig
from rpo.renderer.glare import SUN_DISK_RADIANCE, SUN_RADIUS, add_sun, outside_field
from rpo.renderer.lighting import Lighting, Sensor
from rpo.renderer.render import Renderer

SMALL = StereoRig(160, 120, 35.0, 0.4)
R_18 = np.array([0.0, -18.0, 0.0])


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _angles(rig, sun):
    """Angle [rad] between each pixel centre's ray and ``sun`` (camera frame)."""
    u, v = np.meshgrid((np.arange(rig.width) - rig.cx) / rig.fx, (np.arange(rig.height) - rig.cy) / rig.fy)
    rays = np.stack([u, v, np.ones_like(u)], axis=-1)
    cross = np.linalg.norm(np.cross(rays, sun), axis=-1)
    return np.arctan2(cross, rays @ sun)


def test_outside_field_is_the_angle_beyond_the_nearer_edge():
    half_x = np.arctan(0.5 * SMALL.width / SMALL.fx)
    assert outside_field(_unit([0.1, -0.05, 1.0]), SMALL) == 0.0
    a = half_x + np.radians(3.0)
    assert outside_field(np.array([np.sin(a), 0.0, np.cos(a)]), SMALL) == pytest.approx(np.radians(3.0))
    assert outside_field(np.array([0.0, 0.0, -1.0]), SMALL) == np.inf


def test_disk_at_the_projected_pixel_and_inverse_square_glare():
    sun = _unit([0.12, -0.08, 1.0])
    rad = np.zeros((SMALL.height, SMALL.width), np.float32)
    light = Lighting(sun_bloom=4.0)
    assert add_sun(rad, np.zeros_like(rad, bool), sun, SMALL, light) is True
    rho = _angles(SMALL, sun)
    disk = rad == np.float32(SUN_DISK_RADIANCE)
    np.testing.assert_array_equal(disk, rho <= SUN_RADIUS * (1 + 1e-6))
    # pinhole projection of the direction: the disk's centroid (a few px wide at this focal length)
    v, u = np.nonzero(disk)
    u_sun, v_sun = SMALL.cx + SMALL.fx * sun[0] / sun[2], SMALL.cy + SMALL.fy * sun[1] / sun[2]
    assert u.size >= 3 and abs(u.mean() - u_sun) <= 1.0 and abs(v.mean() - v_sun) <= 1.0
    far = rho > np.radians(2.0)
    np.testing.assert_allclose(rad[far], 4.0 * (np.radians(1.0) / rho[far]) ** 2, rtol=1e-3)


def test_target_hides_the_sun_and_sunshade_cuts_it_off():
    sun = _unit([0.05, 0.02, 1.0])
    rad = np.full((SMALL.height, SMALL.width), 0.3, np.float32)
    hidden = np.ones_like(rad, bool)  # the target covers the whole disk
    assert add_sun(rad, hidden, sun, SMALL, Lighting()) is True  # in the field, but not seen
    assert np.all(rad == np.float32(0.3))
    half_x = np.arctan(0.5 * SMALL.width / SMALL.fx)
    beyond = np.array([np.sin(half_x + np.radians(6.0)), 0.0, np.cos(half_x + np.radians(6.0))])
    assert add_sun(rad, np.zeros_like(hidden), beyond, SMALL, Lighting(flare_deg=5.0)) is False
    assert np.all(rad == np.float32(0.3))  # past the sunshade's cut-off: nothing
    near = np.array([np.sin(half_x + np.radians(2.0)), 0.0, np.cos(half_x + np.radians(2.0))])
    assert add_sun(rad, np.zeros_like(hidden), near, SMALL, Lighting(flare_deg=5.0)) is False
    assert rad.max() > 0.3 and not np.any(rad == np.float32(SUN_DISK_RADIANCE))  # flare, no disk
    assert rad[:, -1].mean() > rad[:, 0].mean()  # brighter on the Sun's side


def test_rendered_sun_saturates_both_images_at_the_same_pixel():
    ren = Renderer(rig=SMALL, sensor=Sensor(read_noise=0.0))
    # Sun up and to the right of the target's silhouette (u 22-105, v 27-85 px), 15 deg off the boresight
    sun_K = _unit([0.2, -0.18, 1.0])
    sun_C = D_KC.T @ sun_K
    fr = ren.render(R_18, IDENTITY_Q, sun_C)
    assert fr.sun_in_fov
    u_sun = int(round(SMALL.cx + SMALL.fx * sun_K[0] / sun_K[2]))
    v_sun = int(round(SMALL.cy + SMALL.fy * sun_K[1] / sun_K[2]))
    for img, mask in ((fr.left, fr.mask), (fr.right, fr.mask_right)):
        assert not mask[v_sun, u_sun] and img[v_sun, u_sun] == 255
    behind = ren.render(R_18, IDENTITY_Q, -sun_C)  # the Sun behind the camera: no glare
    assert not behind.sun_in_fov and behind.left[~behind.mask].max() <= 1
