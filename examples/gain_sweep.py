"""Sweep a controller gain through the Python API and print a table.

The truth loop (dynamics + controller fed the true states, no vision) is the
control-design loop: a few seconds of wall time per 1000 s simulated. For each
position sliding-surface slope ``k_p`` (eq. 7) it runs the paper's manoeuvre
(station keeping at [0, 18, 0] m in {T}, up to [0, 18, 10] m and back) and
reports the position error and the fuel spent.

    python examples/gain_sweep.py                       # 1000 s, k_p = 0.02 0.05 0.1
    python examples/gain_sweep.py --stop-time 100 --gains 0.03 0.08
"""

from __future__ import annotations

import argparse

import numpy as np

import rpo

SETTLE_S = 60.0  # the initial transient the error statistics skip [s]


def sweep(gains: list[float], stop_time: float) -> list[dict]:
    """One truth-loop run per ``k_p`` value; a row of numbers for each."""
    rows = []
    for k_p in gains:
        result = rpo.run("truth_loop", stop_time=stop_time, set={"controller.k_p": k_p})
        t = result.time
        err = np.linalg.norm(result.column("controller.r_e_C"), axis=1)  # |r - r_req| [m]
        late = err[t >= min(SETTLE_S, t[-1])]
        # delta-v from the force actually applied: sum |F| dt / m over the recorded grid
        force = np.linalg.norm(result.column("dynamics.F_applied_C"), axis=1)
        delta_v = float(np.sum(force[:-1] * np.diff(t)) / 3.59)
        rows.append({"k_p [1/s]": k_p, "max err [m]": float(late.max()), "RMS err [m]": float(np.sqrt(np.mean(late ** 2))),
                     "delta-v [m/s]": delta_v, "wall [s]": result.wall_time})
    return rows


def print_table(rows: list[dict]) -> None:
    """The rows as an aligned text table."""
    heads = list(rows[0])
    print("  ".join(f"{h:>13}" for h in heads))
    for row in rows:
        print("  ".join(f"{row[h]:>13.4g}" for h in heads))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=1000.0, help="simulated time per run [s]")
    parser.add_argument("--gains", type=float, nargs="+", default=[0.02, 0.05, 0.1], help="k_p values [1/s]")
    args = parser.parse_args(argv)
    print_table(sweep(args.gains, args.stop_time))


if __name__ == "__main__":
    main()
