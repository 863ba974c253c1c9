"""Scenario A in process, from the CG camera or from a replay folder, and a known lens to distort with.

Used by ``test_replay.py``. The systems are plain blocks through the master's
in-process adapter (no FMI): the same blocks the FMUs wrap, so a broken FMU
build elsewhere does not stop the image tests.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from rpo.blocks.constants import R_E, mean_motion
from rpo.blocks.dynamics import DynamicsBlock
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.frames import angle_between
from rpo.blocks.replay import ReplayBlock
from rpo.blocks.replay.sequence import read_sequence
from rpo.blocks.scene.calibration import StereoCalibration, write_calibration
from rpo.blocks.scene.rig import StereoRig
from rpo.renderer.block import CameraBlock
from rpo.systems.images_out import ImageSaver
from rpo.systems.master.inprocess import BlockSystem, simulate_blocks
from rpo.systems.master.options import RunOptions
from rpo.systems.reports.common import vector
from rpo.systems.wiring import connect_vision

ALT = 500e3
I_T = [1300.0, 0, 0, 0, 1700.0, 0, 0, 0, 2000.0]
RECORD = ["estimator.r_CT_C_est", "estimator.q_TC_est", "estimator.est_valid", "estimator.images_processed",
          "dynamics.r_CT_C", "dynamics.q_TC"]


def _system(camera, estimator_params: dict) -> BlockSystem:
    n = mean_motion(R_E + ALT)
    dyn = DynamicsBlock({"altitude_m": ALT, "r_TC_H0": [0.0, 18.7, 0.0], "omega_IT_T0": [0.008, -0.010, 0.012],
                         "I_T": I_T, "omega_IC_C0": [0.0, 0.0, n], "sun_H0": [0.3, 1.0, 0.4]})
    est = VisionEstimatorBlock({"altitude_m": ALT, "I_T": I_T, "r_CT_C0": [0.0, -18.7, 0.0], **estimator_params})
    s = BlockSystem("scenario_a_replay", base_step=0.5)
    s.add("dynamics", dyn, 0.5)
    s.add("camera", camera, 5.0)
    s.add("estimator", est, 0.5)
    # a replay camera has no pose inputs; no controller, so no thrust
    connect_vision(s, camera_inputs=isinstance(camera, CameraBlock), applied_thrust=False)
    return s


def cg_run(folder: Path, stop: float) -> np.ndarray:
    """Scenario A with the CG camera, its pairs saved into ``folder``; the recorded samples."""
    saver = ImageSaver(folder, "camera", rig=StereoRig())
    return simulate_blocks(_system(CameraBlock(), {}), RunOptions(stop_time=stop, record=RECORD,
                                                                  observers=(saver,))).samples


def replay_run(folder: Path, stop: float) -> np.ndarray:
    """The same system with a replay of ``folder`` for the camera; the estimator on its calibration."""
    calibration = str(folder / "calibration.yaml")
    camera = ReplayBlock({"folder": str(folder)})
    return simulate_blocks(_system(camera, {"calibration": calibration}),
                           RunOptions(stop_time=stop, record=RECORD)).samples


def lens(rig: StereoRig) -> StereoCalibration:
    """A known physical rig near ``rig``: radial and tangential distortion, a right camera turned 0.3 deg."""
    K1 = np.array([[rig.fx * 1.004, 0, rig.cx + 3.0], [0, rig.fx * 0.998, rig.cy - 2.0], [0, 0, 1]])
    K2 = np.array([[rig.fx * 0.996, 0, rig.cx - 2.5], [0, rig.fx * 1.003, rig.cy + 1.5], [0, 0, 1]])
    Rd = Rotation.from_rotvec(np.radians([0.12, -0.25, 0.10])).as_matrix()  # |.| = 0.3 deg
    return StereoCalibration(K1, [-0.10, 0.04, 0.0008, -0.0006, 0.0], K2, [-0.08, 0.03, -0.0005, 0.0007, 0.0],
                             Rd, -Rd @ [rig.baseline, 0.0, 0.0], rig.width, rig.height)


def distort_folder(src: Path, dst: Path) -> StereoCalibration:
    """Copy a CG replay folder as the physical rig of :func:`lens` would have imaged it.

    Each physical pixel fetches the ideal image where its ray meets the
    ideal camera: ``cv2.undistortPoints`` through (K, D), the rotation from
    the physical to the ideal camera, the ideal K (bicubic).
    """
    seq = read_sequence(src)
    rig = seq.calibration.rectified_rig()
    c = lens(rig)
    grid = np.stack(np.meshgrid(np.arange(rig.width, dtype=np.float32), np.arange(rig.height, dtype=np.float32)),
                    axis=-1).reshape(-1, 1, 2)
    maps = []
    for K, D, R_phys_to_ideal in ((c.K1, c.D1, np.eye(3)), (c.K2, c.D2, c.R.T)):
        uv = cv2.undistortPoints(grid, K, D, R=R_phys_to_ideal, P=rig.K).reshape(rig.height, rig.width, 2)
        maps.append((uv[..., 0].astype(np.float32), uv[..., 1].astype(np.float32)))
    for sub in ("left", "right"):
        (dst / sub).mkdir(parents=True)
    for frame in seq.frames:
        for path, (mx, my) in zip((frame.left, frame.right), maps):
            ideal = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            cv2.imwrite(str(dst / path.relative_to(src)), cv2.remap(ideal, mx, my, cv2.INTER_CUBIC))
    (dst / "index.csv").write_bytes((src / "index.csv").read_bytes())
    write_calibration(c, dst / "calibration.yaml")
    return c


def errors(s: np.ndarray, after: float = 10.0) -> dict[str, float]:
    """RMS position [m] and attitude [deg] error vs the truth, valid estimates after ``after`` s."""
    keep = (s["estimator.est_valid"] > 0.5) & (s["time"] >= after)
    if not keep.any():
        return {"pos_rms": float("nan"), "att_rms": float("nan"), "n": 0}
    pos = np.linalg.norm(vector(s, "estimator.r_CT_C_est") - vector(s, "dynamics.r_CT_C"), axis=1)[keep]
    att = np.array([np.degrees(angle_between(a, b)) for a, b in
                    zip(vector(s, "estimator.q_TC_est", 4)[keep], vector(s, "dynamics.q_TC", 4)[keep])])
    return {"pos_rms": float(np.sqrt(np.mean(pos ** 2))), "att_rms": float(np.sqrt(np.mean(att ** 2))),
            "n": int(keep.sum())}
