"""Bad images reaching the estimator FMU inside the master: flags and a coast, never a crash."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure

pytestmark = pytest.mark.fmu


@pytest.mark.parametrize("text", ["", "not base64 at all!", "aGVsbG8gd29ybGQ="])  # empty, corrupt, not a PNG
def test_corrupt_image_strings_are_flagged_and_coasted(shipped, ramp_fmu, text):
    est_fmu = shipped("proximity").component("estimator").fmu
    s = SystemStructure("bad_images", base_step=0.1)
    # the ramp FMU stands in for the camera: its string output carries the bad "image",
    # its step counter is a new frame number every step
    s.add("source", ramp_fmu, 0.5, label_in=text)
    s.add("estimator", est_fmu, 0.1)
    s.connect("source.label_out", "estimator.img_left")
    s.connect("source.label_out", "estimator.img_right")
    s.connect("source.n_steps", "estimator.frame_count")
    r = simulate_system(s, RunOptions(stop_time=3.0, record=["estimator.meas_reliable", "estimator.est_valid",
                                                          "estimator.images_processed", "estimator.r_CT_C_est"]))
    out = r.samples
    assert out["estimator.images_processed"][-1] >= 5          # every bad pair was looked at ...
    assert np.all(out["estimator.meas_reliable"] == 0.0)        # ... and classified unreliable
    assert np.all(out["estimator.est_valid"] == 0.0)            # never initialised from garbage
    assert np.all(np.isfinite(out["estimator.r_CT_C_est[2]"]))  # outputs stay finite (prediction)
