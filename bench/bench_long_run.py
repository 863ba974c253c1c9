"""Memory over a very long run: the free drift for 100 000 s, results streamed to disk.

    .venv/bin/python bench/bench_long_run.py [--stop 100000] [--output-interval 10] [--every 5000]
    .venv/bin/python bench/bench_long_run.py --in-memory --stop 20000 --output-interval 0.1

Prints the process's resident memory (RSS, from /proc/self/statm) every
``--every`` simulated seconds, then its growth from the first reading after
warm-up (10 % of the run) to the end, per 1000 simulated seconds and per
wall-clock second. With an output folder the samples stream to
``results.csv``; the CSV writer keeps a copy of the rows only up to
``MIRROR_BYTES`` (16 MiB, for the report), then drops it and
``Result.samples`` reads the file back, so the growth after that should be ~0. ``--in-memory``
runs without an output folder, where every sample is kept (the behaviour
before issue 10), for comparison.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import rpo
from rpo.systems.master.observers import Observer

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """Resident memory of this process now [MB]."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 1e6


class RssProbe(Observer):
    """Note (t, RSS, wall) every ``every`` simulated seconds."""

    def __init__(self, every: float) -> None:
        self.every, self.next, self.readings = every, 0.0, []
        self.wall0 = time.perf_counter()

    def on_progress(self, t):
        if t >= self.next:
            self.readings.append((t, rss_mb(), time.perf_counter() - self.wall0))
            print(f"{t:10.0f} s  {self.readings[-1][1]:8.1f} MB  {self.readings[-1][2]:8.1f} s wall", flush=True)
            self.next += self.every


def growth(readings: list[tuple[float, float, float]], warm: float) -> tuple[float, float]:
    """RSS growth after ``warm`` [s sim]: (MB per 1000 s simulated, MB per wall second)."""
    after = [r for r in readings if r[0] >= warm] or readings
    (t0, m0, w0), (t1, m1, w1) = after[0], readings[-1]
    if t1 <= t0:
        return 0.0, 0.0
    return 1000 * (m1 - m0) / (t1 - t0), (m1 - m0) / max(w1 - w0, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=100_000.0, help="simulated time [s]")
    parser.add_argument("--output-interval", type=float, default=10.0, help="recording interval [s]")
    parser.add_argument("--every", type=float, default=5_000.0, help="RSS reading interval [s simulated]")
    parser.add_argument("--in-memory", action="store_true", help="no output folder: samples kept in memory")
    args = parser.parse_args()

    probe = RssProbe(min(args.every, args.stop / 4))
    print(f"free_drift {args.stop:.0f} s, output every {args.output_interval:g} s, "
          f"{'in memory' if args.in_memory else 'streamed to results.csv'}; start {rss_mb():.1f} MB")
    with tempfile.TemporaryDirectory(prefix="rpo-bench-") as tmp:
        out = None if args.in_memory else Path(tmp) / "free_drift"
        result = rpo.run("free_drift", stop_time=args.stop, out=out, output_interval=args.output_interval,
                         observers=[probe])
        probe.on_progress(args.stop)
        size = (out / "results.csv").stat().st_size / 1e6 if out else 0.0
        per_ksim, per_wall = growth(probe.readings, warm=0.1 * args.stop)
        print(f"{len(result.samples)} rows ({size:.1f} MB on disk), wall {result.wall_time:.1f} s "
              f"({result.real_time_factor:.0f}x real time)")
        print(f"RSS growth after warm-up: {per_ksim:+.3f} MB per 1000 s simulated, {per_wall:+.4f} MB per wall s; "
              f"after the report (samples read back): {rss_mb():.1f} MB")


if __name__ == "__main__":
    main()
