"""Scenario A (paper section 2.6) end to end through the master: dynamics + camera + estimator."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.reports.motion import CONVERGED_S, motion_errors, motion_report

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


@pytest.fixture(scope="module")
def run(shipped, tmp_path_factory):
    structure = shipped("motion_estimation")
    out = tmp_path_factory.mktemp("scenario_a")
    result = simulate_system(structure, RunOptions(out_dir=out))
    return structure, result, out


def test_estimates_converge_within_the_targets(run):
    _, result, _ = run
    e = motion_errors(result.samples)
    after = e["t"] >= CONVERGED_S
    assert np.all(result.samples["estimator.est_valid"][after] > 0.5)
    assert e["att_deg"][after].max() <= 2.0      # issue target: attitude error <= 2 deg after convergence
    assert e["pos_m"][after].max() <= 0.2        # and position error <= 0.2 m (1 % of range)


def test_every_image_is_processed(run):
    structure, result, _ = run
    s = result.samples
    n_frames = int(round(structure.stop_time / 5.0))  # pictures at 0, 5, ..., 95 s
    assert int(s["estimator.images_processed"][-1]) == n_frames
    assert int(s["camera.frame_count"][-1]) == n_frames


def test_report_writes_summary_and_figures(run, tmp_path):
    structure, result, out = run
    summary = motion_report(structure, result, tmp_path)
    assert (tmp_path / "summary.txt").is_file() and (tmp_path / "fig8_quaternion.png").is_file()
    assert summary["images_processed"] == 20 and summary["measurements_reliable"] >= 18
    assert (out / "results.csv").is_file()
