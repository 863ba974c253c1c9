"""Recorded images in the loop: saved CG pairs replayed bit for bit, a distorted rig rectified back.

The in-process tests run Scenario A (tumbling target, 18.7 m) as plain blocks
(``replay_cases.py``); the ``fmu`` tests go through ``rpo.run``, ``rpo run``
and libcosim with the built FMUs.
"""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from replay_cases import cg_run, distort_folder, errors, replay_run

from rpo.blocks.replay.sequence import read_sequence
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.block import CameraBlock

STOP = 100.0  # 20 pairs: fewer make the error statistics too noisy to compare within 10 %


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cg") / "images"
    return folder, cg_run(folder, STOP)


def _estimates(s: np.ndarray) -> list[str]:
    return [n for n in s.dtype.names if n.startswith("estimator.")]


def test_replayed_pairs_give_bit_identical_estimates(recorded):
    folder, cg = recorded
    replayed = replay_run(folder, STOP)
    assert cg["estimator.images_processed"][-1] == 20
    for name in _estimates(cg):
        np.testing.assert_array_equal(replayed[name], cg[name], err_msg=name)


def test_the_index_truth_renders_the_saved_pairs(recorded):
    """The index's r_CT_C, q_TC, sun_C are the camera's inputs: rendering them gives the PNGs again.

    From the second pair on (the first is taken at initialisation, before
    the camera's first step, whose inputs the index holds).
    """
    folder, _ = recorded
    seq = read_sequence(folder)
    assert [f.frame for f in seq.frames] == list(range(1, 21)) and seq.times[-1] == 95.0
    assert seq.calibration.is_ideal and seq.calibration.rectified_rig() == StereoRig()
    camera = CameraBlock()
    for frame in seq.frames[1:4]:
        pair = camera.renderer.render(frame.truth["r_CT_C"], frame.truth["q_TC"], frame.truth["sun_C"],
                                      frame=frame.frame - 1)
        np.testing.assert_array_equal(cv2.imread(str(frame.left), cv2.IMREAD_UNCHANGED), pair.left)
        np.testing.assert_array_equal(cv2.imread(str(frame.right), cv2.IMREAD_UNCHANGED), pair.right)


def test_a_distorted_rig_rectified_back_is_within_10_percent(recorded, tmp_path):
    """The CG pairs as a physical rig would take them, then rectified from its calibration.

    Radial (k1 -0.10 / -0.08) and tangential distortion, principal points
    2-3 px off centre, focals 0.2-0.4 % apart, the right camera turned
    0.3 deg. Measured (2026-12-15, after the acquisition commit d38f846):
    position RMS 0.0331 -> 0.0357 m (+8 %), attitude RMS 0.735 -> 0.760 deg
    (+3 %); before it +5 % / +4 %, and bilinear rectification +14 % / +11 %.
    The margin moves with the estimator: re-measure when it changes.
    """
    folder, cg = recorded
    distort_folder(folder, tmp_path / "distorted")
    raw = cv2.imread(str(tmp_path / "distorted" / "left" / "000002.png"), cv2.IMREAD_UNCHANGED)
    assert np.mean(raw != cv2.imread(str(folder / "left" / "000002.png"), cv2.IMREAD_UNCHANGED)) > 0.02
    ideal, rectified = errors(cg), errors(replay_run(tmp_path / "distorted", STOP))
    assert ideal["n"] == rectified["n"] > 150
    assert rectified["pos_rms"] <= 1.10 * ideal["pos_rms"], (ideal, rectified)
    assert rectified["att_rms"] <= 1.10 * ideal["att_rms"], (ideal, rectified)


def test_unrectified_distorted_pairs_are_worse(recorded, tmp_path):
    """The same distorted pairs read as if ideal: rectification is what brings the accuracy back."""
    folder, cg = recorded
    distort_folder(folder, tmp_path / "distorted")
    (tmp_path / "distorted" / "calibration.yaml").write_bytes((folder / "calibration.yaml").read_bytes())
    plain = errors(replay_run(tmp_path / "distorted", 40.0))  # the first 40 s make the point
    # measured: no valid estimate at all in 40 s (rows up to ~5 px apart: stereo finds too little)
    assert plain["n"] == 0 or plain["pos_rms"] > 1.5 * errors(cg[cg["time"] <= 40.0])["pos_rms"], plain


# -- through the FMUs ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    import rpo

    folder = tmp_path_factory.mktemp("fmu") / "images"
    result = rpo.run("motion_estimation", stop_time=30.0, report=False, progress=False, save_images=folder)
    return folder, result.samples


@pytest.mark.fmu
def test_rpo_run_round_trip_is_bit_identical(saved):
    import rpo
    from rpo.systems.replay_system import replace_camera

    folder, cg = saved
    structure = replace_camera(rpo.load_system("motion_estimation"), folder)
    replayed = rpo.run(structure, stop_time=30.0, report=False, progress=False).samples
    assert cg["estimator.images_processed"][-1] == 6
    for name in _estimates(cg):
        np.testing.assert_array_equal(replayed[name], cg[name], err_msg=name)


@pytest.mark.fmu
def test_rpo_run_replay_stops_after_the_last_pair_with_a_report(saved, tmp_path):
    folder, _ = saved
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "rpo.systems.cli", "run", "replay", "--no-progress", "--out", str(out),
                           "--set", f"replay.folder={folder}", "--set", "estimator.r_CT_C0=0,-18.7,0"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())["values"]
    assert summary["simulated_time"] == 25.5  # the last pair at 25 s, one replay step after it
    # every pair fused; the first initialises and is labelled only when the second confirms it
    assert summary["images_processed"] == 6 and summary["measurements_reliable"] == 5
    assert summary["est_position_error_median"] < 0.2 and summary["est_attitude_error_median"] < 3.0
    assert (out / "estimate_vs_truth.png").is_file()


@pytest.mark.fmu
def test_replay_runs_in_libcosim(saved, tmp_path):
    pytest.importorskip("libcosimpy")
    from rpo.systems.libcosim_run import run_libcosim
    from rpo.systems.replay_system import replay
    from rpo.systems.ssp import write_ssd

    folder, _ = saved
    structure = replay(stop_time=20.0)
    structure.set("replay.folder", str(folder))
    structure.set("replay.at_end", "hold")  # libcosim runs to its stop time: no early end
    structure.set("estimator.calibration", str(folder / "calibration.yaml"))
    for i, v in enumerate([0.0, -18.7, 0.0], start=1):
        structure.set(f"estimator.r_CT_C0[{i}]", v)
    write_ssd(structure, tmp_path / "SystemStructure.ssd")
    record = ["replay.t_capture", "estimator.r_CT_C_est[2]", "replay.r_CT_C[2]"]
    theirs = run_libcosim(tmp_path / "SystemStructure.ssd", 20.0, structure.base_step, record)
    # the last step starts at 19.5 s: the pair captured at 15 s (one every 5 s went by)
    np.testing.assert_array_equal(np.unique(theirs["replay.t_capture"]), [0.0, 5.0, 10.0, 15.0])
    assert abs(theirs["estimator.r_CT_C_est[2]"][-1] - theirs["replay.r_CT_C[2]"][-1]) < 0.2


@pytest.mark.fmu
def test_rpo_run_save_images_writes_a_replay_folder(shipped, tmp_path):
    shipped("motion_estimation")  # its FMUs built
    folder = tmp_path / "images"
    proc = subprocess.run([sys.executable, "-m", "rpo.systems.cli", "run", "motion_estimation", "--no-progress",
                           "--stop-time", "6", "--out", str(tmp_path / "out"), "--save-images", str(folder)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    seq = read_sequence(folder)
    np.testing.assert_array_equal(seq.times, [0.0, 5.0])
    assert seq.calibration.rectified_rig() == StereoRig() and "r_CT_C" in seq.frames[1].truth
    proc = subprocess.run([sys.executable, "-m", "rpo.systems.cli", "run", "free_drift", "--no-progress",
                           "--stop-time", "1", "--out", str(tmp_path / "drift"), "--save-images", str(folder)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "save_images: the system has no CG camera (RpoCamera) component" in proc.stderr, proc.stderr
