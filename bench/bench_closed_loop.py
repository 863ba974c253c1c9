"""The full closed loop (paper section 3.3) through the master: wall time, real-time
factor and where the time goes, per FMU.

    .venv/bin/python bench/bench_closed_loop.py [--stop 1000]

Baseline in the same process: the truth-feedback loop (dynamics + controller
FMUs, no camera, no estimator) over the same manoeuvre, so the ratio is the
cost of vision in the loop. Target: the ~1000 s manoeuvre in <= 30 s (>= 30x
real time) on this machine. FMU extraction and instantiation are included.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from rpo.systems.cli import ensure_fmus_built  # noqa: E402
from rpo.systems.library import SYSTEMS  # noqa: E402
from rpo.systems.master.options import RunOptions  # noqa: E402
from rpo.systems.master.run import simulate_system  # noqa: E402
from rpo.systems.ssp import read_system  # noqa: E402


def run(name: str, stop: float):
    structure = read_system(SYSTEMS / f"{name}.ssd")
    ensure_fmus_built(structure)
    return simulate_system(structure, RunOptions(stop_time=stop, output_interval=1.0))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=1000.0)
    args = ap.parse_args()
    run("proximity", 10.0)  # warm imports and the numba cache outside the timing
    truth = run("truth_loop", args.stop)
    loop = run("proximity", args.stop)
    print(f"manoeuvre: {args.stop:.0f} s simulated")
    print(f"truth loop (baseline): {truth.wall_time:6.2f} s wall, {truth.real_time_factor:6.1f}x real time")
    print(f"vision closed loop   : {loop.wall_time:6.2f} s wall, {loop.real_time_factor:6.1f}x real time "
          f"(target >= 30x), {loop.wall_time / truth.wall_time:.1f}x the baseline")
    total = sum(loop.cpu_time.values())
    print("time per FMU (doStep + hand-over):")
    for name, sec in sorted(loop.cpu_time.items(), key=lambda kv: -kv[1]):
        steps = loop.steps[name]
        print(f"  {name:<11} {sec:6.2f} s  {100 * sec / loop.wall_time:5.1f} %  {steps:6d} steps  "
              f"{1e3 * sec / steps:7.2f} ms/step")
    print(f"  master loop, recording, start-up: {loop.wall_time - total:5.2f} s")


if __name__ == "__main__":
    main()
