"""Read a run's results back: from the Result in memory and from results.csv.

``rpo run`` (and ``rpo.run(..., out=DIR)``) stream ``results.csv`` while the
run goes; ``fmpy.util.read_csv`` reads it back as the same kind of numpy
structured array that ``Result.samples`` holds. This script runs the free
drift (dynamics alone), reads the CSV, checks both agree and prints the drift.

    python examples/read_results.py                         # 1200 s into a temporary folder
    python examples/read_results.py --stop-time 100 --out out/free_drift
    python examples/read_results.py --csv out/free_drift/results.csv   # only read an existing file
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from fmpy.util import read_csv

import rpo


def drift_table(samples: np.ndarray, every_s: float) -> list[tuple[float, float, float, float]]:
    """(t, X_H, Y_H, Z_H) of the chaser relative to the target [s, m] every ``every_s``."""
    t = samples["time"]
    picks = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, every_s)).clip(0, len(t) - 1))
    return [(t[i], *(samples[f"dynamics.r_TC_H[{k}]"][i] for k in (1, 2, 3))) for i in picks]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=None, help="simulated time [s] (default the system's)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default a temporary one)")
    parser.add_argument("--csv", type=Path, default=None, help="read this results.csv instead of running")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        if args.csv is None:
            result = rpo.run("free_drift", stop_time=args.stop_time, out=args.out or Path(tmp))
            samples = read_csv(result.csv_path)
            # the file holds what the run recorded, value for value (written with repr)
            if not all(np.array_equal(samples[n], result.samples[n]) for n in result.samples.dtype.names):
                raise SystemExit(f"{result.csv_path} differs from the samples in memory")
            print(f"read {len(samples)} rows x {len(samples.dtype.names)} columns back from {result.csv_path}")
        else:
            samples = read_csv(args.csv)
        every = max((samples["time"][-1] - samples["time"][0]) / 6, 1e-9)
        print(f"{'t [s]':>8} {'X_H [m]':>12} {'Y_H [m]':>12} {'Z_H [m]':>12}")
        for row in drift_table(samples, every):
            print(f"{row[0]:8.1f} {row[1]:12.6f} {row[2]:12.6f} {row[3]:12.6f}")


if __name__ == "__main__":
    main()
