"""Time per image cycle of the vision estimator, split by stage.

Renders a tumbling target (not timed), then runs VisionEstimatorBlock over the
images at a 0.5 s control step with a new pair every 5 s, and prints the median
milliseconds per image cycle for decode, front surface, stereo, ICP and the
filters (fusion of the image plus one predict step), the total against the
100 ms target, and the same cycle with full-frame stereo (``use_roi`` off) as
the in-process baseline (stereo matches only the lit pixels' bounding box of
either region, so on a target alone in the field both cost about the same). Then the tracking cycle with each use of the second
core switched off and on (OpenCV's threads, ICP's threaded neighbour queries),
and the filter predict and the tracking cycle against issue 13's budgets
(0.05 ms, 30 ms) as ratios.

At ``--range`` beyond the estimator's ``direct_range`` (21 m) the ICP stage includes the direct
model-based stereo; the cycle is then also timed without it (``direct_range`` out of reach), and
compared with issue 11's 50 ms at any range.

    python bench/bench_estimator_cycle.py [n_images] [--range 35]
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


def tumbling_pairs(n: int, range_m: float = 18.7) -> list[tuple[float, dict, np.ndarray, np.ndarray]]:
    """``(t, camera outputs, r_CT_C, q_TC)`` every 5 s of a target turning at 1 deg/s, ``range_m`` away."""
    cam = CameraBlock()
    r = np.array([0.0, -range_m, 0.0])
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


PREDICT_BUDGET_MS, CYCLE_BUDGET_MS = 0.05, 30.0  # issue 13, stage budgets
ANY_RANGE_BUDGET_MS = 50.0  # issue 11: the tracking cycle at any range


def predict_ms(pairs, params: dict, n: int = 500) -> tuple[float, float]:
    """Median [ms] of the filters' predict (``Fusion.advance``) and of a whole block step without image."""
    est = VisionEstimatorBlock(params)
    cam = pairs[0][1]
    est.initialize(0.0, {"img_left": cam["img_left"], "img_right": cam["img_right"], "frame_count": 1})
    u = {"frame_count": 1}
    adv, step = [], []
    for k in range(n):  # 0.2 s, the closed loop's estimator step
        tic = time.perf_counter()
        est.fusion.advance(k * 0.2, 0.2)
        adv.append(time.perf_counter() - tic)
        tic = time.perf_counter()
        est.step(100.0 + k * 0.2, 0.2, u)
        step.append(time.perf_counter() - tic)
    return 1e3 * float(np.median(adv)), 1e3 * float(np.median(step))


def levers(pairs, params: dict) -> None:
    """Tracking cycle with and without each use of the second core (issue 13.5)."""
    import importlib

    import cv2

    icp = importlib.import_module("rpo.blocks.estimator.icp")  # the module: the package exports a function icp

    cv_threads, workers = cv2.getNumThreads(), icp.QUERY_WORKERS
    threads = max(2, cv_threads)
    print("\nsecond-core levers: median tracking cycle [ms] (OpenCV threads, ICP query threads)")
    try:
        for cv_n, icp_n in ((1, 1), (threads, 1), (1, 2), (threads, 2)):
            cv2.setNumThreads(cv_n)
            icp.QUERY_WORKERS = icp_n
            times, *_ = run(pairs, params)
            total = sum(float(np.median(v[1:])) for v in times.values())
            print(f"  opencv {cv_n}, icp {icp_n}: {total:6.1f}  (stereo {np.median(times['stereo'][1:]):5.1f}, "
                  f"icp {np.median(times['icp'][1:]):5.1f})")
    finally:
        cv2.setNumThreads(cv_threads)
        icp.QUERY_WORKERS = workers


def main(argv: list[str]) -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n_images", type=int, nargs="?", default=12)
    parser.add_argument("--range", type=float, default=18.7, dest="range_m", help="target range [m]")
    args = parser.parse_args(argv[1:])
    n = args.n_images
    print(f"rendering {n} pairs at {args.range_m:g} m (not timed) ...")
    pairs = tumbling_pairs(n, args.range_m)
    base = {"r_CT_C0": [0.0, -args.range_m, 0.0], "q_TC0": [0.0, 0.0, 0.0, 1.0]}
    run(pairs[:2], base)  # warm-up: imports, kd-tree and embree first calls
    results = {}
    cases = [("ROI (default)", base), ("full frame (baseline)", {**base, "use_roi": False})]
    direct = args.range_m > VisionEstimatorBlock(base).pipeline.direct_range
    if direct:
        cases.append(("without the direct stereo", {**base, "direct_range": 1e9}))
    for label, params in cases:
        times, e_r, e_q = run(pairs, params)
        med = {s: float(np.median(v[1:])) for s, v in times.items()}  # first image: initialisation
        results[label] = sum(med.values())
        print(f"\n{label}: median ms per image cycle over {n - 1} images")
        for s in STAGES:
            print(f"  {s:14s} {med[s]:7.1f}" + ("  (direct stereo included)" if s == "icp" and direct
                                                and label != "without the direct stereo" else ""))
        print(f"  {'total':14s} {results[label]:7.1f}  (target <= 100 ms)")
        print(f"  last errors: position {e_r:.3f} m, attitude {e_q:.2f} deg")
    ratio = results["full frame (baseline)"] / results["ROI (default)"]
    print(f"\nspeed-up of the ROI cycle over the full-frame baseline: {ratio:.2f}x")
    if direct:
        print(f"the direct stereo's share: {results['ROI (default)'] - results['without the direct stereo']:.1f} ms"
              " an image")
    levers(pairs, base)

    adv, step = predict_ms(pairs, base)
    cycle = results["ROI (default)"]
    print("\nagainst the stage budgets (ratio <= 1 meets it):")
    print(f"  predict (filters, one 0.2 s step)   {adv:7.3f} ms / {PREDICT_BUDGET_MS} ms = "
          f"{adv / PREDICT_BUDGET_MS:5.2f}  (issue 13)")
    if not direct:  # issue 13's budget is the main job's, 17-21 m
        print(f"  tracking cycle (per image, ROI)     {cycle:7.1f} ms / {CYCLE_BUDGET_MS:.0f} ms   = "
              f"{cycle / CYCLE_BUDGET_MS:5.2f}  (issue 13, the main job's range)")
    print(f"  tracking cycle (per image, ROI)     {cycle:7.1f} ms / {ANY_RANGE_BUDGET_MS:.0f} ms   = "
          f"{cycle / ANY_RANGE_BUDGET_MS:5.2f}  (issue 11, any range)")
    print(f"  (whole estimator step without an image, inputs and outputs included: {step:.3f} ms)")


if __name__ == "__main__":
    main(sys.argv)
