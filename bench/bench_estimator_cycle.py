"""Time per image cycle of the vision estimator, split by stage.

Renders a tumbling target (not timed), then runs VisionEstimatorBlock over the
images at a 0.5 s control step with a new pair every 5 s, and prints the median
milliseconds per image cycle for decode, front surface, stereo, ICP and the
filters (fusion of the image plus one predict step), the total against the
100 ms target, and the same cycle with full-frame stereo (``use_roi`` off) as
the in-process baseline.

    python bench/bench_estimator_cycle.py [n_images]
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("NUMBA_CACHE_DIR", os.path.expanduser("~/.cache/rpo-cosim/numba"))

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rpo.blocks.estimator.block import VisionEstimatorBlock  # noqa: E402
from rpo.blocks.frames import angle_between  # noqa: E402
from rpo.renderer.block import CameraBlock  # noqa: E402

STAGES = ("decode", "front_surface", "stereo", "icp", "filters")
IMAGE_PERIOD, STEP = 5.0, 0.5


def tumbling_pairs(n: int) -> list[tuple[float, dict, np.ndarray, np.ndarray]]:
    """``(t, camera outputs, r_CT_C, q_TC)`` every 5 s of a target turning at 1 deg/s."""
    cam = CameraBlock()
    r = np.array([0.0, -18.7, 0.0])
    sun = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])
    rate = np.deg2rad([0.4, -0.6, 0.7])
    out = []
    for k in range(n):
        t = k * IMAGE_PERIOD
        q = Rotation.from_rotvec(rate * t).as_quat()
        y = cam.initialize(t, {"r_CT_C": r, "q_TC": q, "sun_C": sun}) if k == 0 else \
            cam.step(t, IMAGE_PERIOD, {"r_CT_C": r, "q_TC": q, "sun_C": sun})
        out.append((t, dict(y), r, q))
    return out


def run(pairs, params: dict) -> tuple[dict[str, list[float]], float, float]:
    """Stage times [ms] per image, and the last position [m] and attitude [deg] errors."""
    est = VisionEstimatorBlock(params)
    times: dict[str, list[float]] = {s: [] for s in STAGES}
    q_id = np.array([0.0, 0.0, 0.0, 1.0])
    e_r = e_q = float("nan")
    for k, (t, cam, r, q) in enumerate(pairs):
        u = {"img_left": cam["img_left"], "img_right": cam["img_right"], "frame_count": cam["frame_count"],
             "t_capture": t, "q_CI": q_id, "q_HI": q_id, "F_C": np.zeros(3), "omega_gyro_C": np.zeros(3)}
        tic = time.perf_counter()
        y = est.initialize(t, u) if k == 0 else est.step(t, STEP, u)
        total = 1e3 * (time.perf_counter() - tic)
        ms = est.last_measurement.timings_ms
        for s in STAGES[:-1]:
            times[s].append(ms.get(s, 0.0))
        times["filters"].append(total - sum(ms.values()))
        # errors of the estimate fused from this image (outputs at t + STEP, the target
        # turns ~0.5 deg in that time: compared with the truth at the capture time)
        e_r = float(np.linalg.norm(y["r_CT_C_est"] - r))
        e_q = float(np.degrees(angle_between(y["q_TC_est"], q)))
        for j in range(1, int(IMAGE_PERIOD / STEP)):  # coast to the next image (filters only)
            est.step(t + j * STEP, STEP, u)
    return times, e_r, e_q


def main(argv: list[str]) -> None:
    n = int(argv[1]) if len(argv) > 1 else 12
    print(f"rendering {n} pairs (not timed) ...")
    pairs = tumbling_pairs(n)
    base = {"r_CT_C0": [0.0, -18.7, 0.0], "q_TC0": [0.0, 0.0, 0.0, 1.0]}
    run(pairs[:2], base)  # warm-up: imports, kd-tree and embree first calls
    results = {}
    for label, params in (("ROI (default)", base), ("full frame (baseline)", {**base, "use_roi": False})):
        times, e_r, e_q = run(pairs, params)
        med = {s: float(np.median(v[1:])) for s, v in times.items()}  # first image: initialisation
        results[label] = sum(med.values())
        print(f"\n{label}: median ms per image cycle over {n - 1} images")
        for s in STAGES:
            print(f"  {s:14s} {med[s]:7.1f}")
        print(f"  {'total':14s} {results[label]:7.1f}  (target <= 100 ms)")
        print(f"  last errors: position {e_r:.3f} m, attitude {e_q:.2f} deg")
    ratio = results["full frame (baseline)"] / results["ROI (default)"]
    print(f"\nspeed-up of the ROI cycle over the full-frame baseline: {ratio:.2f}x")

    est = VisionEstimatorBlock(base)
    est.initialize(0.0, {"img_left": pairs[0][1]["img_left"], "img_right": pairs[0][1]["img_right"],
                         "frame_count": 1})
    tic = time.perf_counter()
    for k in range(200):
        est.step(k * 0.1, 0.1, {"frame_count": 1})
    print(f"filter predict step (no image): {1e3 * (time.perf_counter() - tic) / 200:.3f} ms")


if __name__ == "__main__":
    main(sys.argv)
