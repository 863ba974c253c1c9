"""Scenario A of the paper (section 2.6, Fig. 7-8): estimate a tumbling target's motion.

The chaser is held about 18.7 m from a target tumbling at 1 deg/s; every 5 s
the stereo camera images it, and the estimator (stereo -> front surface ->
ICP -> EKF) tracks its relative position and attitude. The scenario report's
summary comes back as a dict; with ``--out`` the figures are written too.

    python examples/scenario_a.py                         # 100 s, summary only
    python examples/scenario_a.py --out out/scenario_a    # + results.csv, Fig. 7-8
    python examples/scenario_a.py --stop-time 20          # a quick look
"""

from __future__ import annotations

import argparse

import numpy as np

import rpo


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=100.0, help="simulated time [s]")
    parser.add_argument("--out", default=None, help="folder for results.csv, summary and figures")
    args = parser.parse_args(argv)

    result = rpo.run("motion_estimation", stop_time=args.stop_time, out=args.out)
    for key, value in result.summary.items():
        print(f"{key:<56} {value}")
    # the estimate against the truth, straight from the samples
    err = np.linalg.norm(result.column("estimator.r_CT_C_est") - result.column("dynamics.r_CT_C"), axis=1)
    print(f"{'final estimation error |r_CT_C| [m]':<56} {err[-1]:.4g}")
    print(f"{'images processed':<56} {int(result.samples['estimator.images_processed'][-1])}")


if __name__ == "__main__":
    main()
