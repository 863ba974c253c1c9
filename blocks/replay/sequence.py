"""A recorded stereo sequence on disk: the index, the images, the calibration.

The folder format (``docs/images.md``)::

    DIR/index.csv          frame,t_capture,left,right[,truth columns]
    DIR/calibration.yaml   the rig (rpo.blocks.scene.calibration; or calibration.json)
    DIR/left/000001.png    8-bit grey, lossless (any file cv2.imread reads)
    DIR/right/000001.png

``left``/``right`` are paths relative to ``DIR``. Capture times ``t_capture``
[s] must increase strictly. Optional truth columns, all of a group or none:
``r_CT_C[1..3]`` [m], ``q_TC[1..4]`` (scalar-last), ``sun_C[1..3]``, and
``target_in_fov`` (0/1).

Images are read as they are needed. An 8-bit grey image is used as it is;
a colour image (3 or 4 channels, 8-bit) is converted to grey with
``cv2.cvtColor`` (OpenCV's BGR luma, 0.299 R + 0.587 G + 0.114 B); a 16-bit
image is refused (its scale is the lab's to choose: 12-bit data in a 16-bit
file wants ``>> 4``, 16-bit data ``>> 8``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rpo.blocks.errors import ParameterError
from rpo.blocks.scene.calibration import CalibrationError, StereoCalibration, read_calibration

__all__ = ["SequenceError", "Frame", "Sequence", "TRUTH_COLUMNS", "read_sequence", "load_pair", "find_calibration"]

TRUTH_COLUMNS = {"r_CT_C": 3, "q_TC": 4, "sun_C": 3}
REQUIRED = ("frame", "t_capture", "left", "right")
CALIBRATION_NAMES = ("calibration.yaml", "calibration.yml", "calibration.json")


class SequenceError(ParameterError):
    """A replay folder, index or image that cannot be used as it is."""


@dataclass(frozen=True)
class Frame:
    """One row of the index: a stereo pair and what is known about it.

    Attributes
    ----------
    frame : int
        The frame number written in the index.
    t_capture : float
        Capture time [s].
    left, right : Path
        The image files.
    truth : dict
        ``r_CT_C`` (3,) [m], ``q_TC`` (4,), ``sun_C`` (3,) where the index has them.
    target_in_fov : bool or None
        The index's ``target_in_fov`` column (None without one).
    """

    frame: int
    t_capture: float
    left: Path
    right: Path
    truth: dict
    target_in_fov: bool | None = None


@dataclass(frozen=True)
class Sequence:
    """The frames of a folder in capture order, and its calibration.

    Attributes
    ----------
    folder : Path
    frames : tuple of Frame
    calibration : StereoCalibration
    """

    folder: Path
    frames: tuple[Frame, ...]
    calibration: StereoCalibration

    @property
    def times(self) -> np.ndarray:
        """Capture times [s], increasing."""
        return np.array([f.t_capture for f in self.frames])


def find_calibration(folder: Path) -> Path:
    """The calibration file of a replay folder (``calibration.yaml``, ``.yml`` or ``.json``)."""
    for name in CALIBRATION_NAMES:
        if (folder / name).is_file():
            return folder / name
    raise CalibrationError(f"{folder}: no calibration file ({', '.join(CALIBRATION_NAMES)})")


def read_sequence(folder: str | Path, calibration: str | Path = "") -> Sequence:
    """Read and check a replay folder's index (not its images).

    Parameters
    ----------
    folder : str or Path
        The folder with ``index.csv``.
    calibration : str or Path, optional
        Calibration file; ``""``: the folder's own (:func:`find_calibration`).

    Returns
    -------
    Sequence

    Raises
    ------
    SequenceError
        No folder or index, missing columns, bad or non-increasing times,
        missing image files: one line naming the file (and row).
    CalibrationError
        No or a bad calibration file.
    """
    folder = Path(folder)
    index = folder / "index.csv"
    if not folder.is_dir():
        raise SequenceError(f"{folder}: replay folder not found")
    if not index.is_file():
        raise SequenceError(f"{index}: index file not found (a replay folder needs index.csv, docs/images.md)")
    with open(index, newline="") as f:
        rows = list(csv.DictReader(f))
        header = rows[0].keys() if rows else []
    missing = [c for c in REQUIRED if c not in header]
    if not rows or missing:
        raise SequenceError(f"{index}: " + (f"missing column(s) {missing}" if rows else "no rows"))
    frames = tuple(_frame(folder, index, n, row) for n, row in enumerate(rows, start=2))
    _check_times(index, frames)
    calib = read_calibration(Path(calibration) if str(calibration) else find_calibration(folder))
    return Sequence(folder, frames, calib)


def _frame(folder: Path, index: Path, line: int, row: dict) -> Frame:
    where = f"{index} line {line}"
    try:
        number, t = int(row["frame"]), float(row["t_capture"])
    except (TypeError, ValueError):
        raise SequenceError(f"{where}: frame {row['frame']!r} / t_capture {row['t_capture']!r} "
                            f"are not an integer and a number") from None
    if not math.isfinite(t):
        raise SequenceError(f"{where}: t_capture is {t}")
    paths = []
    for side in ("left", "right"):
        path = folder / (row[side] or "")
        if not row[side] or not path.is_file():
            raise SequenceError(f"{path}: {side} image of frame {number} not found ({where})")
        paths.append(path)
    truth = {}
    for name, size in TRUTH_COLUMNS.items():
        cells = [row.get(f"{name}[{i}]") for i in range(1, size + 1)]
        if all(c in (None, "") for c in cells):
            continue
        try:
            truth[name] = np.array([float(c) for c in cells])
        except (TypeError, ValueError):
            raise SequenceError(f"{where}: {name}[1..{size}] must all be numbers, got {cells}") from None
    fov = row.get("target_in_fov")
    return Frame(number, t, paths[0], paths[1], truth, None if fov in (None, "") else fov.strip() in ("1", "True"))


def _check_times(index: Path, frames: tuple[Frame, ...]) -> None:
    for k in range(1, len(frames)):
        a, b = frames[k - 1], frames[k]
        if not b.t_capture > a.t_capture:
            word = "duplicate" if b.t_capture == a.t_capture else "decreasing"
            raise SequenceError(f"{index}: {word} capture time at frame {b.frame} (t_capture {b.t_capture!r} s "
                                f"after {a.t_capture!r} s of frame {a.frame}); times must increase strictly")


def load_pair(frame: Frame, calibration: StereoCalibration) -> tuple[np.ndarray, np.ndarray]:
    """Read one pair as 8-bit grey images of the calibration's size.

    Parameters
    ----------
    frame : Frame
        The index row.
    calibration : StereoCalibration
        Gives the expected image size.

    Returns
    -------
    left, right : (H, W) uint8 ndarray

    Raises
    ------
    SequenceError
        Unreadable file, 16-bit image, or a size that is not the calibration's.
    """
    return tuple(_load(path, calibration) for path in (frame.left, frame.right))


def _load(path: Path, calibration: StereoCalibration) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise SequenceError(f"{path}: not an image file OpenCV can read")
    if img.dtype != np.uint8:
        raise SequenceError(f"{path}: {img.dtype} image; replay takes 8-bit images: convert it first "
                            f"(12-bit data in 16 bits: >> 4, 16-bit: >> 8; docs/images.md)")
    if img.ndim == 3:
        if img.shape[2] not in (3, 4):
            raise SequenceError(f"{path}: {img.shape[2]}-channel image; expected grey, BGR or BGRA")
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if img.shape != (calibration.height, calibration.width):
        raise SequenceError(f"{path}: image is {img.shape[1]}x{img.shape[0]} px, the calibration "
                            f"({calibration.source}) is for {calibration.width}x{calibration.height}")
    return img
