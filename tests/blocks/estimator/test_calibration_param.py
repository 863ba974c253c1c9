"""The estimator's ``calibration`` parameter: its rig is the file's rectified rig."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.errors import ParameterError
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.scene.calibration import StereoCalibration, write_calibration
from rpo.blocks.scene.rig import StereoRig

FAST = {"n_model_samples": 500, "n_front_points": 50}  # the rig is all these tests look at


def test_the_calibration_replaces_the_typed_rig(tmp_path):
    K = np.array([[800.0, 0, 330.0], [0, 804.0, 250.0], [0, 0, 1]])
    c = StereoCalibration(K, np.zeros(5), K, np.zeros(5), np.eye(3), [-0.25, 0.0, 0.0], 800, 600)
    path = write_calibration(c, tmp_path / "rig.json")
    rig = VisionEstimatorBlock({**FAST, "calibration": str(path), "width": 640, "baseline": 0.4}).rig
    assert (rig.width, rig.height, rig.baseline) == (800, 600, 0.25)
    assert rig.fx == pytest.approx(802.0) and rig.cx == 399.5  # mean focal, centred principal point


def test_an_ideal_calibration_gives_the_typed_rig_exactly(tmp_path):
    typed = VisionEstimatorBlock(FAST).rig
    path = write_calibration(StereoCalibration.ideal(typed), tmp_path / "c.yaml")
    assert VisionEstimatorBlock({**FAST, "calibration": str(path)}).rig == typed == StereoRig()


def test_a_missing_calibration_is_a_parameter_error_naming_it(tmp_path):
    with pytest.raises(ParameterError, match=r"block estimator: .*nowhere.yaml: calibration file not found"):
        VisionEstimatorBlock({**FAST, "calibration": str(tmp_path / "nowhere.yaml")})
