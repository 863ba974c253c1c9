"""Save a run's stereo pairs as a replay folder (``rpo run --save-images DIR``).

:class:`ImageSaver` watches the camera component: at each step after which
its ``frame_count`` has changed it decodes ``img_left``/``img_right``
(:mod:`rpo.blocks.imagecodec`), writes them as lossless PNG and appends one
row to ``index.csv``: the frame, its capture time and the camera's inputs
over that capture (the true ``r_CT_C``, ``q_TC``, ``sun_C``) and
``target_in_fov``. ``calibration.yaml`` is the camera's ideal rig, read from
the camera's own parameters. Each pair's files are on disk before its row,
and each row is one unbuffered write: a run that fails keeps every pair
before the failure. The folder is what :class:`~rpo.blocks.replay.ReplayBlock`
reads (``docs/images.md``).
"""

from __future__ import annotations

from pathlib import Path

import cv2

from rpo.blocks.imagecodec import decode_image
from rpo.blocks.replay.sequence import TRUTH_COLUMNS
from rpo.blocks.scene.calibration import StereoCalibration, write_calibration
from rpo.blocks.scene.rig import StereoRig
from rpo.systems.errors import OutputError
from rpo.systems.master.observers import Observer
from rpo.systems.outputs import LineWriter

__all__ = ["ImageSaver", "INDEX_COLUMNS"]

_TRUTH = [f"{name}[{i}]" for name, size in TRUTH_COLUMNS.items() for i in range(1, size + 1)]
INDEX_COLUMNS = ["frame", "t_capture", "left", "right", *_TRUTH, "target_in_fov"]
_RIG = ("width", "height", "hfov_deg", "baseline")


class ImageSaver(Observer):
    """Write every new stereo pair of a camera component into a replay folder.

    Parameters
    ----------
    folder : str or Path
        Created if missing; one that already holds an ``index.csv`` is refused
        (a recording is never mixed with another).
    component : str
        The camera component (``"camera"`` in the shipped systems).
    rig : StereoRig, optional
        The camera's rig; default: read from the camera's parameters (an
        FMU's; plain blocks in process do not show theirs).

    Raises
    ------
    OutputError
        The folder holds a recording or cannot be created.
    """

    def __init__(self, folder: str | Path, component: str = "camera", rig: StereoRig | None = None) -> None:
        self.folder, self.component, self.rig = Path(folder), component, rig
        if (self.folder / "index.csv").exists():
            raise OutputError(f"{self.folder}: already holds a recording (index.csv); save images into a new folder")
        self.saved = 0
        self._last = None
        self._index: LineWriter | None = None

    def on_start(self, columns, t0, t_stop):
        try:
            for sub in ("left", "right"):
                (self.folder / sub).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{self.folder}: cannot create the image folder: {exc.strerror}") from None
        self._index = LineWriter(self.folder / "index.csv")
        self._index.write(",".join(INDEX_COLUMNS) + "\n", "the header")

    def on_step(self, component, t_end, view):
        """Save the camera's pair if ``frame_count`` changed since the last one saved."""
        if component != self.component or self._index is None:
            return
        count = view["frame_count"]
        if count == self._last:
            return
        if self._last is None:  # the first step: the rig is known now, from the camera itself
            rig = self.rig or StereoRig(*view.get(*_RIG))
            write_calibration(StereoCalibration.ideal(rig), self.folder / "calibration.yaml")
        self._last = count
        self._save(count, view)

    def _save(self, count: int, view) -> None:
        left, right, t_cap, in_fov = view.get("img_left", "img_right", "t_capture", "target_in_fov")
        truth = view.get(*_TRUTH)
        names = [f"{side}/{count:06d}.png" for side in ("left", "right")]
        for name, text in zip(names, (left, right)):
            path = self.folder / name
            img = decode_image(text, f"{self.component}.img_{name.split('/')[0]}")
            if not cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
                raise OutputError(f"{path}: OpenCV could not write the image")
        row = [str(count), repr(float(t_cap)), *names, *(repr(float(v)) for v in truth), str(int(bool(in_fov)))]
        self._index.write(",".join(row) + "\n", f"frame {count}")
        self.saved += 1

    def on_finish(self, ok, message=""):
        if self._index is not None:
            self._index.close()
            self._index = None
