"""The closed loop with vision (paper section 3.3) through the master, on shortened runs.

The full 1000 s run is the main job (``rpo run``); its numbers are in the
summary it writes. Here: the first 300 s (station keeping and the start of
the move up), the same with frame drops and a camera blackout, and the same
system in libcosim.
"""

from __future__ import annotations

import numpy as np
import pytest

from rpo.blocks.scene.rig import StereoRig
from rpo.systems.master.manipulators import Blackout, RandomDrops
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.reports.common import vector
from rpo.systems.reports.proximity import SETTLE_S, errors

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
STOP = 300.0


def in_fov(samples) -> np.ndarray:
    """Whether the target centre projects inside the left image at each sample."""
    rig = StereoRig()
    uv, _, depth = rig.project(vector(samples, "dynamics.r_CT_C"))
    return (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < rig.width) & (uv[:, 1] >= 0) & (uv[:, 1] < rig.height)


@pytest.fixture(scope="module")
def nominal(shipped):
    return simulate_system(shipped("proximity"), RunOptions(stop_time=STOP, output_interval=0.5))


def test_position_error_within_half_a_metre_after_settling(nominal):
    e = errors(nominal.samples)
    after = e["t"] >= SETTLE_S
    assert np.abs(e["pos_err_T"][after]).max() <= 0.5  # issue 6 target, per axis


def test_target_stays_in_the_field_of_view(nominal):
    s = nominal.samples
    assert in_fov(s).all()
    assert np.degrees(s["controller.theta_LOS"]).max() < 17.5  # half the 35 deg HFOV
    assert int(s["estimator.images_processed"][-1]) == int(STOP / 5.0)


def test_robust_to_dropped_frames_and_a_blackout(shipped):
    drops, blackout = RandomDrops("camera", 0.2, seed=11), Blackout("camera", 100.0, 130.0)
    r = simulate_system(shipped("proximity"), RunOptions(stop_time=STOP, output_interval=0.5,
                                                             manipulators=(drops, blackout)))
    e = errors(r.samples)
    after = e["t"] >= SETTLE_S
    assert len(blackout.dropped) == 6 and len(drops.dropped) >= 5  # the faults really happened
    assert np.abs(e["pos_err_T"][after]).max() <= 1.0
    assert in_fov(r.samples).all()
    assert r.samples["estimator.est_valid"][e["t"] >= 140.0].min() > 0.5  # tracking resumed after the blackout


def test_libcosim_runs_the_same_ssp_and_agrees(shipped, tmp_path):
    pytest.importorskip("libcosimpy")
    import zipfile

    from rpo.systems.libcosim_run import run_libcosim
    from rpo.systems.ssp import write_ssp

    structure = shipped("proximity")
    stop = 30.0
    ssp = write_ssp(structure, tmp_path / "proximity.ssp")
    folder = tmp_path / "unzipped"
    zipfile.ZipFile(ssp).extractall(folder)
    record = [f"dynamics.r_TC_H[{i}]" for i in (1, 2, 3)]
    theirs = run_libcosim(folder / "SystemStructure.ssd", stop, structure.base_step,
                          [*record, "estimator.icp_residual"])
    # libcosim exchanges values in initialisation mode: the camera's first pair is of the
    # true initial pose and the estimator measures it there, as under the rpo master
    assert theirs["estimator.icp_residual"][0] > 0.0  # -1: no image measured yet
    # libcosim publishes a step's outputs when the step ends (an image reaches the estimator
    # 5 s after capture; every edge one step late): the rpo master's end-of-step algorithm
    # does the same and agrees to round-off (measured 1e-14 m; 0.098 m while libcosim's
    # first pair was rendered from the dynamics' port defaults). 1 um leaves room for
    # summation order only.
    same = simulate_system(structure, RunOptions(stop_time=stop, record=["dynamics.r_TC_H"],
                                                 algorithm="end-of-step")).samples
    for name in record:
        np.testing.assert_allclose(theirs[name], same[name][1:], rtol=0.0, atol=1e-6)
    # Gauss-Seidel (the default) measures each image at its capture time: the paths differ
    # by 0.18 m over 30 s, within the loop's own error band around the reference
    ours = simulate_system(structure, RunOptions(stop_time=stop, record=["dynamics.r_TC_H"])).samples
    for name in record:
        np.testing.assert_allclose(theirs[name], ours[name][1:], atol=0.25)
    assert np.linalg.norm([theirs[n][-1] - theirs[n][0] for n in record]) > 0.1  # it moved


def test_report_writes_summary_and_figures(shipped, nominal, tmp_path):
    from rpo.systems.reports.proximity import proximity_report

    summary = proximity_report(shipped("proximity"), nominal, tmp_path)
    for name in ("summary.txt", "summary.json", "fig11_path_T.png", "fig12_xyz_T.png", "fig13_fov.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert summary["images_processed"] == int(STOP / 5.0)
    assert summary["judged_after"] == 60.0 and max(summary["position_error_max_abs_T"]) <= 0.5


def test_report_of_a_run_shorter_than_the_settling_time(shipped, tmp_path):
    from rpo.systems.reports.proximity import proximity_report

    short = simulate_system(shipped("proximity"), RunOptions(stop_time=10.0))
    summary = proximity_report(shipped("proximity"), short, tmp_path)  # judged over the whole run
    assert summary["judged_after"] == 0.0 and summary["images_processed"] == 2
