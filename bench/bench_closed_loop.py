"""The main job (paper section 3.3) through the master: wall time, real-time factor,
where the time goes per FMU, and each stage against its budget (issue 13).

    .venv/bin/python bench/bench_closed_loop.py [--stop 1000]

Runs, in one process after a 10 s warm-up (imports, numba cache):

1. the truth-feedback loop (dynamics + controller FMUs, no camera, no
   estimator) over the same manoeuvre: the baseline, so the ratio is the cost
   of vision in the loop;
2. the vision closed loop as ``rpo run`` records it (every output at every
   base step), through a timed CSV writer: its share of the run is the
   recording budget (<= 3 %).

Then the stages against their budgets, as ratios (<= 1 meets it): the render of
a stereo pair (camera FMU time per step, encoding included), the controller
step (controller FMU time per step, FMI included), the start-up (imports and
instantiating the four FMUs, a fresh process), and the main job as the issue
counts it (<= 15 s): ``rpo run`` on defaults, the whole process from its start
to its exit, figures included, in a fresh interpreter with a warm cache. The
in-process simulation above it is shown for where the time goes, not against
that budget. The estimator's cycle and prediction budgets are in
``bench_estimator_cycle.py``.
Timings on a shared machine are noisy: compare ratios within one run.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from rpo.systems.cli import ensure_fmus_built  # noqa: E402
from rpo.systems.library import SYSTEMS  # noqa: E402
from rpo.systems.master.observers import CsvWriter  # noqa: E402
from rpo.systems.master.options import RunOptions  # noqa: E402
from rpo.systems.master.run import simulate_system  # noqa: E402
from rpo.systems.ssp import read_system  # noqa: E402

#: stage -> budget (issue 13): seconds
BUDGETS = {"main job, whole process": 15.0, "render per pair": 20e-3, "controller step": 50e-6, "start-up": 1.5,
           "CSV writer share": 0.03}

_STARTUP = """
import time; t0, c0 = time.perf_counter(), time.process_time()
from rpo.systems.library import SYSTEMS
from rpo.systems.master.slaves import open_slaves
from rpo.systems.ssp import read_system
with open_slaves(read_system(SYSTEMS / "proximity.ssd").components):
    print(time.perf_counter() - t0, time.process_time() - c0)
"""


class TimedCsv(CsvWriter):
    """The run's CSV writer, timing its own rows."""

    seconds = 0.0

    def on_sample(self, t, row):
        c0 = time.perf_counter()
        super().on_sample(t, row)
        self.seconds += time.perf_counter() - c0


def run(name: str, stop: float, observers=()):
    structure = read_system(SYSTEMS / f"{name}.ssd")
    ensure_fmus_built(structure)
    return simulate_system(structure, RunOptions(stop_time=stop, output_interval=1.0 if not observers else None,
                                                 observers=observers))


def startup(repeat: int = 3) -> float:
    """Seconds from a fresh interpreter to the four FMUs instantiated (warm caches), best of ``repeat``.

    Prints the process CPU time beside the wall time: on a loaded machine the
    wall time is mostly waiting for a core.
    """
    runs = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", _STARTUP], capture_output=True, text=True, check=True)
        runs.append(tuple(map(float, out.stdout.split()[-2:])))
    wall, cpu = min(runs)
    print(f"start-up (best of {repeat}): {wall:.2f} s wall, {min(c for _, c in runs):.2f} s CPU")
    return wall


def whole_process() -> float:
    """Wall seconds of ``rpo run`` on defaults (the main job), a fresh interpreter to its exit."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", "import sys; from rpo.systems.cli import main; sys.exit(main())",
               "run", "--no-progress", "--out", tmp]
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, text=True, check=True)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=1000.0)
    args = ap.parse_args()
    run("proximity", 10.0)  # warm imports and the numba cache outside the timing
    truth = run("truth_loop", args.stop)
    with tempfile.TemporaryDirectory() as tmp:
        writer = TimedCsv(Path(tmp) / "results.csv")
        t0 = time.perf_counter()
        loop = run("proximity", args.stop, observers=[writer])
        wall = time.perf_counter() - t0
    print(f"manoeuvre: {args.stop:.0f} s simulated, every output recorded every base step")
    print(f"truth loop (baseline): {truth.wall_time:6.2f} s wall, {truth.real_time_factor:6.1f}x real time")
    print(f"vision closed loop   : {wall:6.2f} s wall, {args.stop / wall:6.1f}x real time, "
          f"{wall / truth.wall_time:.1f}x the baseline")
    total = sum(loop.cpu_time.values())
    print("time per FMU (doStep + hand-over):")
    for name, sec in sorted(loop.cpu_time.items(), key=lambda kv: -kv[1]):
        steps = loop.steps[name]
        print(f"  {name:<11} {sec:6.2f} s  {100 * sec / wall:5.1f} %  {steps:6d} steps  "
              f"{1e3 * sec / steps:7.2f} ms/step")
    print(f"  CSV writer  {writer.seconds:6.2f} s  {100 * writer.seconds / wall:5.1f} %")
    print(f"  master loop, other recording, start-up: {wall - total - writer.seconds:5.2f} s")
    # the budget is the default main job's (1000 s): only measured when this run is that long
    measured = {"main job, whole process": whole_process() if args.stop == 1000.0 else float("nan"),
                "render per pair": loop.cpu_time["camera"] / loop.steps["camera"],
                "controller step": loop.cpu_time["controller"] / loop.steps["controller"],
                "start-up": startup(), "CSV writer share": writer.seconds / wall}
    print("stage budgets (ratio <= 1 meets it):")
    for stage, budget in BUDGETS.items():
        value = measured[stage]
        shown = f"{100 * value:.1f} %" if stage.endswith("share") else _seconds(value)
        print(f"  {stage:<23} {shown:>10}  budget {_seconds(budget) if 'share' not in stage else '3 %':>8}"
              f"  ratio {value / budget:5.2f}")


def _seconds(s: float) -> str:
    return f"{s:.2f} s" if s >= 0.1 else f"{1e3 * s:.2f} ms" if s >= 1e-3 else f"{1e6 * s:.0f} us"


if __name__ == "__main__":
    main()
