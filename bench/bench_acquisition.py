"""Global acquisition: cost and outcome from random attitudes (issue 11 part 1).

Renders the default target at ``n`` random attitudes (seeded) 18 m away, then
acquires each pair from an identity prior 2.5 m off with
``MeasurementPipeline.acquire`` (whole-image stereo, 60 attitude hypotheses,
coarse ICP, refinement, the ambiguity rule, then the tracking measurement
from the acquired pose). Prints, per pose, the outcome (right: <= 2 deg and
0.1 m; wrong: reliable but farther; ambiguous or failed) and the wall time,
then the counts and the median / max wall and CPU time (with the load
average: on a shared machine the wall time is the load's). Then the tracking cycle (decode to
ICP) from a prediction 2 deg / 0.2 m off, with the range-sized disparity
search and with the former fixed 48 px, interleaved so both see the same load.

    python bench/bench_acquisition.py [n]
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
from rpo.renderer.render import Renderer  # noqa: E402

SUN_C = np.array([0.2, 0.9, 0.3]) / np.linalg.norm([0.2, 0.9, 0.3])
R_TRUE = np.array([0.3, -18.0, 0.2])


def main(n: int) -> None:
    """Acquire ``n`` random attitudes, then time the tracking cycle both ways."""
    ren, pipe = Renderer(), VisionEstimatorBlock().pipeline
    fixed = VisionEstimatorBlock({"stereo_num_disparities": 48}).pipeline
    counts, times, cpu, frames = {"right": 0, "wrong": 0, "ambiguous/failed": 0}, [], [], []
    for k in range(n):
        q = Rotation.random(random_state=100 + k).as_quat()
        fr = ren.render(R_TRUE, q, SUN_C)
        frames.append((fr, q))
        tic, tic_cpu = time.perf_counter(), time.process_time()
        m = pipe.acquire(0.0, fr.left, fr.right, np.array([0.0, 0.0, 0.0, 1.0]), R_TRUE + [1.5, 2.0, -1.0])
        times.append(time.perf_counter() - tic)
        cpu.append(time.process_time() - tic_cpu)  # CPU seconds of this process: less load-dependent
        att, pos = np.degrees(angle_between(m.q_TC, q)), np.linalg.norm(m.r_CT_C - R_TRUE)
        what = ("right" if att <= 2.0 and pos <= 0.1 else "wrong") if m.ok else "ambiguous/failed"
        counts[what] += 1
        print(f"{k:3d} {what:17s} {att:7.2f} deg {pos:6.3f} m {times[-1]:6.2f} s wall {cpu[-1]:6.2f} s CPU  "
              f"{m.reason[:60]}")
    print(f"\n{counts}; acquisition wall time median {np.median(times):.2f} s, max {max(times):.2f} s; "
          f"CPU median {np.median(cpu):.2f} s, max {max(cpu):.2f} s (load average {os.getloadavg()[0]:.1f})")
    cycles: dict[str, list[float]] = {"range-sized": [], "fixed 48 px": []}
    for fr, q in frames:
        q0 = (Rotation.from_rotvec(np.radians([2.0, -1.0, 1.0])) * Rotation.from_quat(q)).as_quat()
        for name, p in (("range-sized", pipe), ("fixed 48 px", fixed)):
            tic = time.perf_counter()
            p.measure(0.0, fr.left, fr.right, q0, R_TRUE + [0.1, 0.15, -0.1])
            cycles[name].append(1e3 * (time.perf_counter() - tic))
    for name, ms in cycles.items():
        print(f"tracking cycle, {name}: median {np.median(ms):.1f} ms over {len(ms)} images")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
