"""What recording costs: ``free_drift`` recorded every step against every 10 s.

    .venv/bin/python bench/bench_recording.py [--stop 1200] [--repeat 3]

The dynamics FMU alone, 1200 s at 0.1 s (12 000 steps, 52 outputs), streamed to
``results.csv`` at two output intervals in the same process, alternating, best
of ``--repeat`` (the least disturbed run on a shared machine). Prints the wall
and CPU time of each and the ratio every step / every 10 s (issue 13 target:
<= 1.25), and the cost per recorded row. Start-up (extraction, instantiation)
is included in both, as a user sees it.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rpo.fmus.build import FMU_DIR, build_fmu
from rpo.systems.library import SYSTEMS
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.ssp import read_system

INTERVALS = (10.0, 0.1)


def one_run(fmu: Path, stop: float, interval: float, out: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one recorded ``free_drift`` run."""
    structure = read_system(SYSTEMS / "free_drift.ssd")
    for component in structure.components:  # the dynamics FMU of this very checkout
        component.fmu = fmu
    w0, c0 = time.perf_counter(), time.process_time()
    simulate_system(structure, RunOptions(stop_time=stop, output_interval=interval, out_dir=out))
    return time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=1200.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    best: dict[float, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", Path(tmp))
        one_run(fmu, 10.0, 0.1, Path(tmp) / "warm")  # imports outside the timing
        for i in range(args.repeat):
            for interval in INTERVALS:
                wall, cpu = one_run(fmu, args.stop, interval, Path(tmp) / f"run{i}_{interval}")
                old = best.get(interval, (float("inf"), float("inf")))
                best[interval] = (min(old[0], wall), min(old[1], cpu))
    steps = int(round(args.stop / 0.1))
    print(f"free_drift {args.stop:.0f} s at 0.1 s ({steps} steps), results.csv streamed, best of {args.repeat}")
    for interval in INTERVALS:
        wall, cpu = best[interval]
        print(f"  every {interval:>4} s: {wall:6.3f} s wall  {cpu:6.3f} s CPU")
    (w10, c10), (w1, c1) = best[10.0], best[0.1]
    rows = steps - int(args.stop / 10.0)
    print(f"ratio every step / every 10 s: {w1 / w10:5.2f} wall, {c1 / c10:5.2f} CPU (target <= 1.25)")
    print(f"cost per extra row: {1e6 * (c1 - c10) / rows:6.1f} us CPU")


if __name__ == "__main__":
    main()
