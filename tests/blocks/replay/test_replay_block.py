"""The replay camera: which pair it publishes when, and one-line errors for bad folders."""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
import pytest

from rpo.blocks.imagecodec import decode_image
from rpo.blocks.replay import ReplayBlock, SequenceError, end_of_sequence
from rpo.blocks.scene.calibration import CalibrationError, StereoCalibration, write_calibration
from rpo.blocks.scene.rig import StereoRig

RIG = StereoRig(64, 48, 35.0, 0.4)  # what make_replay_folder writes by default

def rewrite_index(folder: Path, edit) -> None:
    with open(folder / "index.csv", newline="") as f:
        rows = list(csv.reader(f))
    rows = edit(rows)
    with open(folder / "index.csv", "w", newline="") as f:
        csv.writer(f).writerows(rows)


def test_publishes_the_latest_pair_at_or_before_t(make_replay_folder, tmp_path):
    pairs = make_replay_folder(tmp_path)
    block = ReplayBlock({"folder": str(tmp_path)})
    y = block.initialize(0.0, {})
    assert y["frame_count"] == 1 and y["t_capture"] == 0.0 and y["truth_known"]
    np.testing.assert_array_equal(decode_image(y["img_left"]), pairs[0][0])
    assert block.step(4.9, 0.1, {})["frame_count"] == 1  # 5 s not reached yet
    y = block.step(5.0, 0.5, {})
    assert y["frame_count"] == 2 and y["t_capture"] == 5.0
    np.testing.assert_array_equal(decode_image(y["img_right"]), pairs[1][1])
    np.testing.assert_allclose(y["r_CT_C"], [0.2, -18.0, 0.0])
    y = block.step(7.5, 0.5, {})
    assert y["frame_count"] == 2  # held between captures
    assert block.step(100.0, 0.5, {})["frame_count"] == 3  # at_end="hold": the last pair stays


def test_at_end_stop_refuses_the_first_step_after_the_last_pair(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path)
    block = ReplayBlock({"folder": str(tmp_path), "at_end": "stop"})
    block.initialize(0.0, {})
    assert block.step(10.0, 0.5, {})["frame_count"] == 3
    with pytest.raises(SequenceError, match=r"end of the sequence \(3 pairs, the last captured at 10 s\)"):
        block.step(10.5, 0.5, {})
    assert end_of_sequence({"folder": str(tmp_path), "at_end": "stop"}) == 10.0
    assert end_of_sequence({"folder": str(tmp_path), "at_end": "hold"}) is None


def test_before_the_first_capture_there_is_no_pair_and_time_offset_shifts(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path, times=(1000.0, 1005.0), truth=False)
    block = ReplayBlock({"folder": str(tmp_path), "time_offset": 997.0})
    y = block.initialize(0.0, {})
    assert y["frame_count"] == 0 and y["img_left"] == "" and not y["truth_known"]
    y = block.step(3.0, 0.5, {})
    assert y["frame_count"] == 1 and y["t_capture"] == 3.0 and not y["truth_known"]


def test_a_distorted_calibration_rectifies_the_pair(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path)
    c = StereoCalibration(RIG.K, [-0.2, 0.05, 0.001, 0.001, 0.0], RIG.K, np.zeros(5), np.eye(3),
                          [-0.4, 0.0, 0.0], 64, 48)
    write_calibration(c, tmp_path / "calibration.yaml")
    raw = cv2.imread(str(tmp_path / "left" / "000001.png"), cv2.IMREAD_UNCHANGED)
    y = ReplayBlock({"folder": str(tmp_path)}).initialize(0.0, {})
    left = decode_image(y["img_left"])
    assert left.shape == raw.shape and not np.array_equal(left, raw)  # remapped
    np.testing.assert_array_equal(decode_image(y["img_right"]),  # no distortion: the right one is the same
                                  cv2.imread(str(tmp_path / "right" / "000001.png"), cv2.IMREAD_UNCHANGED))


def test_colour_images_are_converted_to_grey(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path)
    bgr = np.random.default_rng(2).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "left" / "000001.png"), bgr)
    y = ReplayBlock({"folder": str(tmp_path)}).initialize(0.0, {})
    np.testing.assert_array_equal(decode_image(y["img_left"]), cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))


def _one_line(exc_info, *words):
    text = str(exc_info.value)
    assert "\n" not in text and all(w in text for w in words), text


def test_missing_folder_index_image_or_calibration(make_replay_folder, tmp_path):
    with pytest.raises(SequenceError) as info:
        ReplayBlock({"folder": str(tmp_path / "nowhere")})
    _one_line(info, "nowhere: replay folder not found")
    make_replay_folder(tmp_path / "a")
    (tmp_path / "a" / "right" / "000002.png").unlink()
    with pytest.raises(SequenceError) as info:
        ReplayBlock({"folder": str(tmp_path / "a")})
    _one_line(info, "right/000002.png: right image of frame 2 not found", "index.csv line 3")
    make_replay_folder(tmp_path / "b")
    (tmp_path / "b" / "calibration.yaml").unlink()
    with pytest.raises(CalibrationError) as info:
        ReplayBlock({"folder": str(tmp_path / "b")})
    _one_line(info, "no calibration file")
    (tmp_path / "b" / "index.csv").unlink()
    with pytest.raises(SequenceError) as info:
        ReplayBlock({"folder": str(tmp_path / "b")})
    _one_line(info, "index.csv: index file not found")


@pytest.mark.parametrize("t2, word", [("0.0", "duplicate"), ("-1.0", "decreasing")])
def test_times_must_increase(make_replay_folder, tmp_path, t2, word):
    make_replay_folder(tmp_path)
    rewrite_index(tmp_path, lambda rows: [r if r[0] != "2" else [r[0], t2, *r[2:]] for r in rows])
    with pytest.raises(SequenceError) as info:
        ReplayBlock({"folder": str(tmp_path)})
    _one_line(info, "index.csv", f"{word} capture time at frame 2")


def test_bad_index_cells_and_columns(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path)
    rewrite_index(tmp_path, lambda rows: [r if r[0] != "3" else [r[0], "soon", *r[2:]] for r in rows])
    with pytest.raises(SequenceError) as info:
        ReplayBlock({"folder": str(tmp_path)})
    _one_line(info, "index.csv line 4", "'soon'")
    rewrite_index(tmp_path, lambda rows: [r[1:] for r in rows])
    with pytest.raises(SequenceError) as info:
        ReplayBlock({"folder": str(tmp_path)})
    _one_line(info, "missing column(s) ['frame']")


def test_wrong_size_and_16_bit_images_name_the_file(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path)
    cv2.imwrite(str(tmp_path / "right" / "000002.png"), np.zeros((40, 64), np.uint8))
    cv2.imwrite(str(tmp_path / "left" / "000003.png"), np.zeros((48, 64), np.uint16))
    block = ReplayBlock({"folder": str(tmp_path)})
    block.initialize(0.0, {})
    with pytest.raises(SequenceError) as info:
        block.step(5.0, 0.5, {})
    _one_line(info, "right/000002.png: image is 64x40 px", "calibration.yaml) is for 64x48")
    with pytest.raises(SequenceError) as info:
        block.step(10.0, 0.5, {})
    _one_line(info, "left/000003.png: uint16 image", ">> 4")


def test_a_calibration_for_another_image_size_is_refused(make_replay_folder, tmp_path):
    make_replay_folder(tmp_path)
    write_calibration(StereoCalibration.ideal(StereoRig(640, 480, 35.0, 0.4)), tmp_path / "big.yaml")
    block = ReplayBlock({"folder": str(tmp_path), "calibration": str(tmp_path / "big.yaml")})
    with pytest.raises(SequenceError) as info:
        block.initialize(0.0, {})
    _one_line(info, "left/000001.png: image is 64x48 px", "big.yaml) is for 640x480")


def test_bad_parameters_and_no_folder():
    with pytest.raises(ValueError, match="at_end must be one of"):
        ReplayBlock({"at_end": "loop"})
    block = ReplayBlock()  # what the FMU's model description is built from
    assert block.initialize(0.0, {})["frame_count"] == 0
    with pytest.raises(SequenceError, match="folder is ''"):
        block.step(0.0, 0.5, {})


def test_docs_hold_the_current_variable_table():
    from rpo.blocks.replay.block import SPEC

    doc = (Path(__file__).resolve().parents[3] / "docs" / "blocks" / "replay.md").read_text()
    assert SPEC.markdown_table() in doc, "docs/blocks/replay.md is stale: paste SPEC.markdown_table()"
