"""Area-integrated pixels: the mean of n x n sub-samples, checked against a render n times finer.

The reference is independent of the crop: the whole scene rendered by a rig with n times the
pixels across and along (same field of view, so sub-pixel ``j`` of pixel ``c`` sits at
``c - 1/2 + (j + 1/2) / n`` exactly as in the crop), no read noise, then averaged over
n x n blocks before the same exposure and rounding.
"""

import numpy as np
import pytest

from rpo.blocks.errors import ParameterError
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.block import CameraBlock
from rpo.renderer.lighting import Sensor
from rpo.renderer.render import AREA_RANGE_M, AREA_SAMPLES, Renderer, samples_at

Q = np.array([0.3, 0.2, -0.1, 0.9]) / np.linalg.norm([0.3, 0.2, -0.1, 0.9])
FAR = np.array([0.4, -35.0, -0.3])
SUN = np.array([0.3, 0.8, 0.5])
SENSOR = Sensor(exposure=0.9, read_noise=0.0)


def _radiance_mean(rig: StereoRig, n: int, r: np.ndarray) -> np.ndarray:
    """Left and right radiance of a render n times finer, averaged over n x n blocks [DN before rounding]."""
    fine = StereoRig(rig.width * n, rig.height * n, rig.hfov_deg, rig.baseline)
    ren = Renderer(rig=fine, sensor=Sensor(exposure=0.9, read_noise=0.0))
    frame = ren.render(r, Q, SUN)
    out = []
    for img in (frame.left, frame.right):
        out.append(img.reshape(rig.height, n, rig.width, n).astype(float).mean(axis=(1, 3)))
    return np.array(out)


@pytest.mark.parametrize("n", [2, 3])
def test_area_pixels_are_the_mean_of_a_finer_render(n):
    rig = StereoRig()
    frame = Renderer(rig=rig, sensor=SENSOR, samples=n).render(FAR, Q, SUN)
    ref = _radiance_mean(rig, n, FAR)
    # the finer render rounds each sub-sample to a DN before the mean: at most 1/2 DN apart, plus the
    # crop's own rounding of the same float32 radiance (1 DN where that lands on a .5)
    for got, want in zip((frame.left, frame.right), ref):
        target = want > 0
        assert target.sum() > 500
        diff = np.abs(got.astype(float) - want)
        assert diff.max() <= 1.0
        assert diff[target].mean() < 0.3
        # the silhouette is area-integrated: pixels part on the target take values between
        partial = (got > 0) & (got < 0.5 * got[target].max())
        assert partial.sum() > 20


def test_one_sample_is_the_point_sampled_image_and_more_change_only_the_radiance():
    point = Renderer(sensor=SENSOR).render(FAR, Q, SUN)
    one = Renderer(sensor=SENSOR, samples=1).render(FAR, Q, SUN)
    area = Renderer(sensor=SENSOR, samples=3).render(FAR, Q, SUN)
    assert np.array_equal(point.left, one.left) and np.array_equal(point.right, one.right)
    # depth and masks stay the pixel centres' (the ground truth the benches compare with)
    assert np.array_equal(point.depth, area.depth)
    assert np.array_equal(point.mask, area.mask) and np.array_equal(point.mask_right, area.mask_right)
    assert not np.array_equal(point.left, area.left)
    # the target's brightness is kept: the mean over the target's box moves by < 2 %
    box = np.ix_(*[np.flatnonzero(point.mask.any(axis=a)) for a in (1, 0)])
    assert abs(area.left[box].mean() / point.left[box].mean() - 1.0) < 0.02


def test_by_range_one_sample_within_the_range_and_more_beyond():
    assert samples_at(0, np.array([0.0, -AREA_RANGE_M, 0.0])) == 1
    assert samples_at(0, np.array([0.0, -18.0, 0.0])) == 1
    assert samples_at(0, np.array([0.5, -20.62, 0.3])) == 1  # the proximity job flies out to 20.6 m
    assert samples_at(0, np.array([0.0, -AREA_RANGE_M - 0.1, 0.0])) == AREA_SAMPLES
    assert samples_at(0, np.array([3.0, -35.0, 2.0])) == AREA_SAMPLES
    assert samples_at(2, np.array([0.0, -35.0, 0.0])) == 2
    assert samples_at(5, np.array([0.0, -5.0, 0.0])) == 5
    # the camera's default is by range: its 18 m picture is the point-sampled one
    near = np.array([0.0, -18.0, 0.0])
    auto = Renderer(sensor=SENSOR, samples=0).render(near, Q, SUN)
    assert np.array_equal(auto.left, Renderer(sensor=SENSOR).render(near, Q, SUN).left)
    far = Renderer(sensor=SENSOR, samples=0).render(FAR, Q, SUN)
    assert np.array_equal(far.left, Renderer(sensor=SENSOR, samples=AREA_SAMPLES).render(FAR, Q, SUN).left)


def test_out_of_view_and_eclipse_with_samples():
    ren = Renderer(sensor=SENSOR, samples=3)
    behind = ren.render(np.array([0.0, 30.0, 0.0]), Q, SUN)
    assert not behind.in_fov and behind.left.max() == 0
    dark = ren.render(FAR, Q, np.zeros(3))  # Earth albedo only: dim, but drawn
    lit = ren.render(FAR, Q, SUN)
    assert 0 < dark.left.max() < lit.left.max()


@pytest.mark.parametrize("bad", [-1, 1.5, True, 9, "3"])
def test_bad_sample_counts_are_refused(bad):
    with pytest.raises(ValueError, match="samples"):
        Renderer(samples=bad)


def test_samples_need_the_raster_back_end():
    with pytest.raises(ValueError, match="raster"):
        Renderer(backend="rays", samples=3)


def test_camera_parameter():
    assert CameraBlock({"samples": 3}).renderer.samples == 3
    assert CameraBlock({}).renderer.samples == 0
    with pytest.raises(ParameterError, match="samples"):
        CameraBlock({"samples": -2})
