"""Stereo calibration in OpenCV's format, and rectification onto an ideal rig.

A :class:`StereoCalibration` holds what ``cv2.stereoCalibrate`` gives: the
camera matrices ``K1``, ``K2``, distortion ``D1``, ``D2`` (OpenCV's order
``k1 k2 p1 p2 [k3 ...]``), and ``R``, ``T`` with ``x_right = R x_left + T``
[m], plus the image size. It is read and written with ``cv2.FileStorage``
(YAML or JSON, by the file's suffix); the node names are OpenCV's
(``K1`` or the stereo sample's ``M1``...), ``image_width``/``image_height``
or ``image_size`` = [width, height].

:class:`Rectifier` undistorts and rectifies a pair (``cv2.stereoRectify`` and
``cv2.initUndistortRectifyMap``) onto an *ideal* centred pinhole rig (mean
focal length, principal point at the image centre, baseline ``|T|``), so the
rectified pair is what a :class:`~rpo.blocks.scene.rig.StereoRig` of the same
size describes and the estimator needs no new camera model. The rectified
left camera keeps the physical left camera's axes as closely as the baseline
direction allows (not OpenCV's half-and-half split of ``R``): the rig's
mounting ``D_KC`` refers to the left camera, so a rotation of the right
camera does not tilt the estimated pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from rpo.blocks.errors import ParameterError
from rpo.blocks.scene.rig import StereoRig

__all__ = ["CalibrationError", "StereoCalibration", "Rectifier", "read_calibration", "write_calibration"]

_NAMES = {"K1": ("K1", "M1"), "D1": ("D1",), "K2": ("K2", "M2"), "D2": ("D2",), "R": ("R",), "T": ("T",)}
_DIST_LENGTHS = (0, 4, 5, 8, 12, 14)  # what OpenCV's distortion models take


class CalibrationError(ParameterError):
    """A calibration file that is missing, unreadable or inconsistent."""


@dataclass(frozen=True)
class StereoCalibration:
    """A stereo calibration (OpenCV's ``stereoCalibrate`` conventions).

    Parameters
    ----------
    K1, K2 : (3, 3) ndarray
        Left and right camera matrices [px].
    D1, D2 : (n,) ndarray
        Distortion ``k1 k2 p1 p2 [k3 ...]``, n in 0, 4, 5, 8, 12, 14.
    R : (3, 3) ndarray
        Rotation left camera -> right camera: ``x_right = R x_left + T``.
    T : (3,) ndarray
        Translation of that transform [m]; ``-R.T @ T`` is the right centre
        seen from the left camera.
    width, height : int
        Image size [px] the calibration is for.
    source : str
        Where it came from, for error messages.
    """

    K1: np.ndarray
    D1: np.ndarray
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    width: int
    height: int
    source: str = field(default="calibration", compare=False)

    def __post_init__(self) -> None:
        for name in ("K1", "K2", "R"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float).reshape(3, 3))
        for name in ("D1", "D2"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float).ravel())
        object.__setattr__(self, "T", np.asarray(self.T, dtype=float).ravel())
        problems = _problems(self)
        if problems:
            raise CalibrationError(f"{self.source}: " + "; ".join(problems))

    @classmethod
    def ideal(cls, rig: StereoRig) -> "StereoCalibration":
        """The calibration of an ideal rig: no distortion, parallel axes.

        Parameters
        ----------
        rig : StereoRig
            Two parallel pinhole cameras, the right one at ``+b x_K``.

        Returns
        -------
        StereoCalibration
            ``K1 = K2 = rig.K``, ``D = 0``, ``R = I``, ``T = [-b, 0, 0]`` m.
        """
        return cls(rig.K, np.zeros(5), rig.K, np.zeros(5), np.eye(3), [-rig.baseline, 0.0, 0.0],
                   int(rig.width), int(rig.height), source="ideal rig")

    @property
    def baseline(self) -> float:
        """Distance between the optical centres ``|T|`` [m]."""
        return float(np.linalg.norm(self.T))

    @property
    def is_ideal(self) -> bool:
        """True when the images need no rectification (an ideal centred rig)."""
        rig = self.rectified_rig()
        return (not self.D1.any() and not self.D2.any() and np.array_equal(self.R, np.eye(3))
                and self.T[0] < 0.0 and not self.T[1:].any()
                and np.allclose(self.K1, rig.K, rtol=1e-12, atol=1e-9)
                and np.allclose(self.K2, rig.K, rtol=1e-12, atol=1e-9))

    def focal(self) -> float:
        """Focal length of the rectified pair: the mean of the four [px]."""
        if np.array_equal(self.K1, self.K2) and self.K1[0, 0] == self.K1[1, 1]:
            return float(self.K1[0, 0])  # exact for an ideal rig: the round trip keeps every bit
        return float(np.mean([self.K1[0, 0], self.K1[1, 1], self.K2[0, 0], self.K2[1, 1]]))

    def rectified_rig(self) -> StereoRig:
        """The ideal rig the rectified pair matches (same size, ``|T|`` baseline).

        Returns
        -------
        StereoRig
            Its ``fx`` equals :meth:`focal` (to the last bit where a
            field of view gives it exactly).
        """
        return StereoRig(self.width, self.height, _hfov_for_focal(self.width, self.focal()), self.baseline)


def _problems(c: StereoCalibration) -> list[str]:
    out = []
    for name in ("K1", "K2"):
        K = getattr(c, name)
        if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]):
            out.append(f"{name} is not a camera matrix (fx, fy > 0, last row 0 0 1): {K.tolist()}")
        elif not (0.0 <= K[0, 2] <= c.width - 1 and 0.0 <= K[1, 2] <= c.height - 1):
            out.append(f"{name} principal point ({K[0, 2]:g}, {K[1, 2]:g}) px lies outside the "
                       f"{c.width}x{c.height} image (a calibration for another image size?)")
    for name in ("D1", "D2"):
        D = getattr(c, name)
        if D.size not in _DIST_LENGTHS or not np.all(np.isfinite(D)):
            out.append(f"{name} must hold 4, 5, 8, 12 or 14 finite coefficients, got {D.tolist()}")
    R = c.R
    if not np.all(np.isfinite(R)) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        out.append(f"R is not a rotation matrix: {R.tolist()}")
    if c.T.size != 3 or not np.all(np.isfinite(c.T)) or not np.linalg.norm(c.T) > 0:
        out.append(f"T must be a non-zero 3-vector [m], got {c.T.tolist()}")
    if int(c.width) != c.width or int(c.height) != c.height or c.width < 16 or c.height < 16:
        out.append(f"image size must be integers >= 16 px, got {c.width}x{c.height}")
    return out


def _hfov_for_focal(width: int, f: float) -> float:
    """Full horizontal FOV [deg] whose :attr:`StereoRig.fx` is ``f``, to the last bit if one exists.

    ``fx = W / (2 tan(hfov / 2))`` and back is not exact in floating point; a
    few neighbouring doubles are tried so that an ideal rig written and read
    back gives the very same rig (bit-identical estimates on replayed images).
    """
    hfov = math.degrees(2.0 * math.atan(0.5 * width / f))
    if StereoRig(width, 16, round(hfov, 9), 1.0).fx == f:
        return round(hfov, 9)  # the round number a user typed (35.0, not 34.99999999999999)
    best = hfov
    for _ in range(8):
        fx = StereoRig(width, 16, hfov, 1.0).fx
        if fx == f:
            return hfov
        hfov = float(np.nextafter(hfov, np.inf if fx > f else -np.inf))
    return best


def read_calibration(path: str | Path) -> StereoCalibration:
    """Read a stereo calibration written by ``cv2.FileStorage`` (YAML or JSON).

    Parameters
    ----------
    path : str or Path
        The file; nodes ``K1`` (or ``M1``), ``D1``, ``K2`` (or ``M2``), ``D2``,
        ``R``, ``T`` and ``image_width``/``image_height`` or ``image_size``.

    Returns
    -------
    StereoCalibration

    Raises
    ------
    CalibrationError
        Missing or unreadable file, a missing node, or inconsistent values;
        one line naming the file.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: calibration file not found")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parser error reaches Python as either
        text = " ".join(str(exc.__cause__ or exc).split())[:160]
        raise CalibrationError(f"{path}: not a readable OpenCV YAML/JSON file ({text})") from None
    try:
        if not fs.isOpened():
            raise CalibrationError(f"{path}: not a readable OpenCV YAML/JSON file")
        values = {}
        for key, aliases in _NAMES.items():
            node = next((fs.getNode(a) for a in aliases if not fs.getNode(a).empty()), None)
            mat = None if node is None else node.mat()
            if mat is None:
                raise CalibrationError(f"{path}: no matrix node {' or '.join(aliases)}")
            values[key] = mat
        width, height = _image_size(fs, path)
    finally:
        fs.release()
    return StereoCalibration(**values, width=width, height=height, source=str(path))


def _image_size(fs: cv2.FileStorage, path: Path) -> tuple[int, int]:
    w, h = fs.getNode("image_width"), fs.getNode("image_height")
    if not w.empty() and not h.empty():
        return int(w.real()), int(h.real())
    size = fs.getNode("image_size")
    if size.isSeq() and size.size() == 2:
        return int(size.at(0).real()), int(size.at(1).real())
    if not size.empty() and size.mat() is not None and size.mat().size == 2:
        return tuple(int(v) for v in size.mat().ravel())
    raise CalibrationError(f"{path}: no image size (image_width and image_height, or image_size: [w, h])")


def write_calibration(calibration: StereoCalibration, path: str | Path) -> Path:
    """Write a calibration with ``cv2.FileStorage`` (``.yaml``/``.yml`` or ``.json``).

    Parameters
    ----------
    calibration : StereoCalibration
        What to write.
    path : str or Path
        The file; its suffix picks the format.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise CalibrationError(f"{path}: a calibration file ends in .yaml, .yml or .json")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("image_width", int(calibration.width))
        fs.write("image_height", int(calibration.height))
        for key in ("K1", "D1", "K2", "D2", "R"):
            value = getattr(calibration, key)
            fs.write(key, value.reshape(1, -1) if key.startswith("D") else value)
        fs.write("T", calibration.T.reshape(3, 1))
    finally:
        fs.release()
    return path


class Rectifier:
    """Undistort and rectify stereo pairs onto :meth:`StereoCalibration.rectified_rig`.

    Parameters
    ----------
    calibration : StereoCalibration
        The physical rig; the maps are computed once here.
    """

    def __init__(self, calibration: StereoCalibration) -> None:
        c = calibration
        self.calibration, self.rig = c, c.rectified_rig()
        size = (c.width, c.height)
        R1, _, _, _, _, _, _ = cv2.stereoRectify(c.K1, c.D1, c.K2, c.D2, size, c.R, c.T.reshape(3, 1),
                                                 flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
        # one common rotation G about the baseline keeps both rectified (x stays along
        # the baseline) and brings the left camera's frame back as close as it can be
        G = _left_anchored(c) @ R1.T
        self.R1, self.R2 = G @ R1, G @ R1 @ c.R.T  # cv2 guarantees R2 = R1 R^T
        P = self.rig.K
        self._maps = [cv2.initUndistortRectifyMap(K, D, Rr, P, size, cv2.CV_32FC1)
                      for K, D, Rr in ((c.K1, c.D1, self.R1), (c.K2, c.D2, self.R2))]

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rectified pair (bicubic interpolation, black outside the image).

        Bicubic, not bilinear: bilinear resampling smooths the texture the
        SAD matcher needs; on Scenario A's CG pairs through a distorted rig
        (``tests/systems/test_replay.py``) it cost +14 % position and +11 %
        attitude RMS error against the CG images, bicubic +5 % and +4 %
        (one estimator version, 2026-12-15).

        Parameters
        ----------
        left, right : (H, W) ndarray
            Images as the physical cameras took them.

        Returns
        -------
        left, right : (H, W) ndarray
            Rectified, same dtype.
        """
        return tuple(cv2.remap(img, mx, my, cv2.INTER_CUBIC, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                     for img, (mx, my) in zip((left, right), self._maps))


def _left_anchored(c: StereoCalibration) -> np.ndarray:
    """Rotation left camera -> rectified frame: x along the baseline, as near the left axes as it can be."""
    e1 = -c.R.T @ c.T  # right centre seen from the left camera
    e1 /= np.linalg.norm(e1)
    e2 = np.cross([0.0, 0.0, 1.0], e1)
    if np.linalg.norm(e2) < 1e-9:
        raise CalibrationError(f"{c.source}: baseline along the optical axis, the pair cannot be rectified")
    e2 /= np.linalg.norm(e2)
    return np.vstack([e1, e2, np.cross(e1, e2)])
