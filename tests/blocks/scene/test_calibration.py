"""Stereo calibration files and rectification, against OpenCV's forward projection."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.ndimage import map_coordinates
from scipy.spatial.transform import Rotation

from rpo.blocks.scene.calibration import (CalibrationError, Rectifier, StereoCalibration, read_calibration,
                                          write_calibration)
from rpo.blocks.scene.rig import StereoRig

B = 0.4  # baseline [m]


def real_calibration(rotvec=(0.004, -0.006, 0.003)) -> StereoCalibration:
    """A physical rig: offset principal points, unequal focals, radial + tangential distortion, a turned right camera."""
    K1 = np.array([[1000.0, 0, 322.0], [0, 1004.0, 236.5], [0, 0, 1]])
    K2 = np.array([[1010.0, 0, 316.0], [0, 1006.0, 242.0], [0, 0, 1]])
    Rd = Rotation.from_rotvec(rotvec).as_matrix()
    return StereoCalibration(K1, [-0.12, 0.05, 0.0010, -0.0008, 0.0], K2, [-0.10, 0.04, -0.0006, 0.0009, 0.0],
                             Rd, -Rd @ [B, 0.0, 0.0], 640, 480)


@pytest.mark.parametrize("suffix", ["yaml", "json"])
def test_files_round_trip_every_value(tmp_path, suffix):
    c = real_calibration()
    back = read_calibration(write_calibration(c, tmp_path / f"rig.{suffix}"))
    for name in ("K1", "D1", "K2", "D2", "R", "T"):
        np.testing.assert_array_equal(getattr(back, name), getattr(c, name))
    assert (back.width, back.height) == (640, 480)


@pytest.mark.parametrize("hfov", [20.0, 35.0, 47.3, 60.0, 90.0])
def test_an_ideal_rig_comes_back_bit_for_bit(tmp_path, hfov):
    rig = StereoRig(640, 480, hfov, 0.4)
    back = read_calibration(write_calibration(StereoCalibration.ideal(rig), tmp_path / "c.yaml"))
    assert back.is_ideal and back.rectified_rig() == rig and back.rectified_rig().fx == rig.fx


def test_opencv_stereo_sample_names_are_read(tmp_path):
    """The stereo_calib sample's M1/M2 and an image_size sequence."""
    c = real_calibration()
    path = tmp_path / "intrinsics.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in (("M1", c.K1), ("D1", c.D1[None]), ("M2", c.K2), ("D2", c.D2[None]), ("R", c.R),
                       ("T", c.T[:, None])):
        fs.write(key, value)
    fs.startWriteStruct("image_size", cv2.FileNode_SEQ)
    fs.write("", 640)
    fs.write("", 480)
    fs.endWriteStruct()
    fs.release()
    back = read_calibration(path)
    np.testing.assert_array_equal(back.K2, c.K2)
    assert (back.width, back.height) == (640, 480) and not back.is_ideal


@pytest.mark.parametrize("change, words", [
    ({"width": 320, "height": 240}, "principal point (322, 236.5) px lies outside the 320x240 image"),
    ({"R": np.diag([1.0, 1.0, -1.0])}, "R is not a rotation matrix"),
    ({"T": [0.0, 0.0, 0.0]}, "T must be a non-zero 3-vector"),
    ({"D1": [0.1, 0.2, 0.3]}, "D1 must hold 4, 5, 8, 12 or 14"),
    ({"K2": np.eye(3) * [-1.0, 1.0, 1.0]}, "K2 is not a camera matrix"),
])
def test_inconsistent_calibrations_are_refused_naming_the_file(tmp_path, change, words):
    c = real_calibration()
    values = {k: getattr(c, k) for k in ("K1", "D1", "K2", "D2", "R", "T", "width", "height")} | change
    path = tmp_path / "bad.yaml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", values.pop("width"))
    fs.write("image_height", values.pop("height"))
    for key, value in values.items():
        fs.write(key, np.asarray(value, dtype=float).reshape(3, -1) if key in ("K1", "K2", "R", "T")
                 else np.asarray(value, dtype=float)[None])
    fs.release()
    with pytest.raises(CalibrationError) as info:
        read_calibration(path)
    assert str(info.value).startswith(str(path)) and words in str(info.value) and "\n" not in str(info.value)


def test_missing_file_or_node_is_one_line(tmp_path):
    with pytest.raises(CalibrationError, match="calibration file not found"):
        read_calibration(tmp_path / "none.yaml")
    path = tmp_path / "partial.yaml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("K1", np.eye(3))
    fs.release()
    with pytest.raises(CalibrationError, match=r"partial.yaml: no matrix node D1"):
        read_calibration(path)
    (tmp_path / "junk.yaml").write_text("not: [a, calibration\n")
    with pytest.raises(CalibrationError, match="junk.yaml: not a readable OpenCV"):
        read_calibration(tmp_path / "junk.yaml")


def _sample(map_xy: tuple[np.ndarray, np.ndarray], u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rectification map (rectified pixel -> source pixel) at fractional pixels, bilinear."""
    return np.stack([map_coordinates(m, [v, u], order=1) for m in map_xy], axis=1)


def test_rectified_pixels_come_from_where_opencv_projects_the_point():
    """Independent reference: cv2.projectPoints of the 3-D point through each physical camera.

    A point seen at rectified left pixel (u, v) with depth z must appear at
    (u - f b / z, v) in the rectified right image (the ideal rig's
    disparity), and the maps must fetch both from where the distorted
    cameras image that point. Tolerance 0.02 px: bilinear sampling of the
    float maps (their own error is far below).
    """
    c = real_calibration()
    rect = Rectifier(c)
    rig = rect.rig
    assert rig.width == 640 and rig.baseline == pytest.approx(B) and rig.cx == 319.5
    np.testing.assert_allclose(rect.R1, np.eye(3), atol=1e-12)  # baseline along x_left: the left axes kept
    rng = np.random.default_rng(3)
    u, v = rng.uniform(120, 520, 40), rng.uniform(90, 390, 40)
    z = rng.uniform(12.0, 25.0, 40)
    X_rect = np.stack([(u - rig.cx) * z / rig.fx, (v - rig.cy) * z / rig.fy, z], axis=1)
    X_left = X_rect @ rect.R1  # R1 maps left -> rectified, rows are R1.T @ x
    X_right = X_left @ c.R.T + c.T
    uv_l, _ = cv2.projectPoints(X_left, np.zeros(3), np.zeros(3), c.K1, c.D1)
    uv_r, _ = cv2.projectPoints(X_right, np.zeros(3), np.zeros(3), c.K2, c.D2)
    u_r = u - rig.fx * B / z
    np.testing.assert_allclose(_sample(rect._maps[0], u, v), uv_l[:, 0], atol=0.02)
    np.testing.assert_allclose(_sample(rect._maps[1], u_r, v), uv_r[:, 0], atol=0.02)


def test_an_ideal_calibration_leaves_the_pair_untouched():
    rig = StereoRig(64, 48, 35.0, 0.4)
    img = np.random.default_rng(0).integers(0, 256, (48, 64), dtype=np.uint8)
    left, right = Rectifier(StereoCalibration.ideal(rig)).rectify(img, img[::-1].copy())
    np.testing.assert_array_equal(left, img)
    np.testing.assert_array_equal(right, img[::-1])
