"""The image saver: lossless PNG, one index row per new frame, on disk before the run ends."""

from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest

from rpo.blocks.imagecodec import encode_image
from rpo.blocks.replay.sequence import read_sequence
from rpo.blocks.scene.rig import StereoRig
from rpo.systems.errors import OutputError
from rpo.systems.images_out import INDEX_COLUMNS, ImageSaver


class FakeCameraView:
    """What a SlaveView of the camera answers: its variables by FMI name."""

    def __init__(self, values: dict) -> None:
        self.values = values

    def get(self, *names):
        return [self.values[n] for n in names]

    def __getitem__(self, name):
        return self.values[name]


def camera_values(count: int, t: float, img: np.ndarray) -> dict:
    pose = {"r_CT_C[1]": 0.1 * count, "r_CT_C[2]": -18.0, "r_CT_C[3]": 1.0 / 3.0,
            "q_TC[1]": 0.0, "q_TC[2]": 0.0, "q_TC[3]": 0.0, "q_TC[4]": 1.0,
            "sun_C[1]": 0.0, "sun_C[2]": 1.0, "sun_C[3]": 0.0}
    return {"frame_count": count, "t_capture": t, "target_in_fov": True, "img_left": encode_image(img),
            "img_right": encode_image(img[::-1].copy(), "png"), "width": 64, "height": 48, "hfov_deg": 35.0,
            "baseline": 0.4, **pose}


def test_each_new_frame_is_on_disk_at_once_and_reads_back(tmp_path):
    rng = np.random.default_rng(0)
    imgs = [rng.integers(0, 256, (48, 64), dtype=np.uint8) for _ in range(2)]
    saver = ImageSaver(tmp_path / "rec")
    saver.on_start([], 0.0, 10.0)
    saver.on_step("camera", 5.0, FakeCameraView(camera_values(1, 0.0, imgs[0])))
    saver.on_step("dynamics", 5.0, FakeCameraView({}))  # other components are not looked at
    saver.on_step("camera", 10.0, FakeCameraView(camera_values(1, 0.0, imgs[0])))  # same frame: nothing new
    saver.on_step("camera", 15.0, FakeCameraView(camera_values(2, 10.0, imgs[1])))
    with open(tmp_path / "rec" / "index.csv", newline="") as f:  # before on_finish: a failed run keeps these
        rows = list(csv.reader(f))
    assert rows[0] == INDEX_COLUMNS and [r[0] for r in rows[1:]] == ["1", "2"]
    saver.on_finish(False, "failed later")
    seq = read_sequence(tmp_path / "rec")
    assert seq.calibration.rectified_rig() == StereoRig(64, 48, 35.0, 0.4)
    np.testing.assert_array_equal(seq.times, [0.0, 10.0])
    assert seq.frames[1].truth["r_CT_C"][2] == 1.0 / 3.0  # written with repr: every bit
    np.testing.assert_array_equal(cv2.imread(str(seq.frames[1].left), cv2.IMREAD_UNCHANGED), imgs[1])
    np.testing.assert_array_equal(cv2.imread(str(seq.frames[1].right), cv2.IMREAD_UNCHANGED), imgs[1][::-1])


def test_a_folder_with_a_recording_is_refused(tmp_path):
    (tmp_path / "index.csv").write_text("frame\n")
    with pytest.raises(OutputError, match="already holds a recording"):
        ImageSaver(tmp_path)
