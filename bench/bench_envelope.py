"""Issue 11's envelope targets: the nominal case, and a campaign's table judged against them.

Not a test: the nominal run takes ~10 s on an idle 2-core machine, the 200-run campaign ~20 min.

    .venv/bin/python bench/bench_envelope.py                       # the nominal case only
    .venv/bin/python bench/bench_envelope.py --seeds 8             # and its spread over camera seeds
    .venv/bin/python bench/bench_envelope.py --table out/campaigns/estimator_envelope
    .venv/bin/rpo campaign estimator_envelope --workers 2          # makes that table

1. **Nominal case** (scenario A as shipped, ``motion_estimation``): attitude error after 20 s,
   median and max, and position error max, against today's 0.72 / 1.44 deg and 0.063 m (issue 11:
   no worse); the estimator's step wall time per image (acquisition included; the master times
   each component's steps), against the 50 ms tracking cycle.
2. **Campaign** (``--table``): success rate (converged, see ``rpo.systems.reports.envelope``)
   with its Wilson interval against >= 95 %, the pooled false-reliable rate against <= 0.5 %,
   and the success rate per bin of each dispersed dimension.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402

NOMINAL = {"est_attitude_error_median": 0.72, "est_attitude_error_max": 1.44, "est_position_error_max": 0.063}
CYCLE_S, SUCCESS, FALSE_RELIABLE = 0.050, 0.95, 0.005  # issue 11's targets


def nominal() -> None:
    """Run scenario A as shipped and print its numbers against the targets."""
    import rpo

    result = rpo.run("motion_estimation")
    v = result.summary
    print(f"nominal scenario A ({v['simulated_time']:.0f} s, wall {result.wall_time:.1f} s)")
    for key, today in NOMINAL.items():
        verdict = "ok" if v[key] <= today * 1.005 else "WORSE"  # no worse to the digits quoted (1.442 is 1.44)
        print(f"  {key:28s} {v[key]:8.3f}  (today {today}; {verdict})")
    cycle = v["estimator_time_per_image"]
    print(f"  {'estimator time per image':28s} {1e3 * cycle:8.1f} ms (target <= {1e3 * CYCLE_S:.0f} ms; "
          f"{'ok' if cycle <= CYCLE_S else 'OVER'}; load average {os.getloadavg()[0]:.1f})")
    print(f"  converged {v['converged']:.0f}, after {v['convergence_time']:.1f} s; false reliable "
          f"{v['false_reliable']:.0f} of {v['measurements_reliable']}")


def seed_spread(n: int) -> None:
    """The nominal case again with ``n`` other camera noise seeds: how far its numbers move by noise alone.

    The "today" references are one seed's numbers; a change that moves them by less than this
    spread is not distinguishable from the sensor noise.
    """
    import rpo

    rows = []
    for seed in range(1, n + 1):
        v = rpo.run("motion_estimation", set={"camera.seed": seed}).summary
        rows.append([v[k] for k in NOMINAL])
        print(f"  camera.seed={seed}: " + ", ".join(f"{k} {x:.3f}" for k, x in zip(NOMINAL, rows[-1])))
    a = np.array(rows)
    print(f"nominal over {n} camera seeds (min / median / max):")
    for j, key in enumerate(NOMINAL):
        print(f"  {key:28s} {a[:, j].min():.3f} / {np.median(a[:, j]):.3f} / {a[:, j].max():.3f}")


def campaign(folder: str) -> None:
    """Print a campaign table's outcome against issue 11's targets."""
    from rpo.systems.campaign.envelope import bin_label, condition_metrics, pooled_rate, summary_keys
    from rpo.systems.campaign.plots import rate_bins
    from rpo.systems.campaign.report import load, wilson_interval

    t = load(folder, units=False)
    n, k = len(t), int(t.columns["passed"].sum())
    lo, hi = wilson_interval(k, n)
    print(f"campaign {folder}: {n} runs")
    print(f"  success rate {k}/{n} = {100 * k / n:.1f} % (95 % {100 * lo:.1f}-{100 * hi:.1f} %; "
          f"target >= {100 * SUCCESS:.0f} %: {'ok' if k / n >= SUCCESS else 'NOT MET'})")
    by_key = {key: name for name, key in summary_keys(t).items()}
    if "false_reliable" in by_key and "measurements_reliable" in by_key:
        e, m = pooled_rate(t, by_key["false_reliable"], by_key["measurements_reliable"])
        print(f"  false reliable {e}/{m} = {100 * e / max(m, 1):.2f} % (target <= {100 * FALSE_RELIABLE:.1f} %: "
              f"{'ok' if m and e / m <= FALSE_RELIABLE else 'NOT MET'})")
    ok = t.columns["passed"].astype(bool)
    for name in condition_metrics(t):
        cells = "  ".join(f"{bin_label(a, b)}: {p}/{r}" for a, b, p, r in rate_bins(t.columns[name].astype(float), ok))
        print(f"  {name:14s} {cells}")
    wall = t.columns["wall_time"].astype(float)
    print(f"  run wall time: median {np.nanmedian(wall):.1f} s, total {np.nansum(wall):.0f} s")


def main(argv: list[str] | None = None) -> int:
    """Command line: the nominal case, then ``--table`` when given."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--table", default=None, help="a campaign folder of estimator_envelope to judge")
    p.add_argument("--no-nominal", action="store_true", help="skip the nominal run")
    p.add_argument("--seeds", type=int, default=0, metavar="N",
                   help="also run the nominal case with camera seeds 1..N and print the spread")
    args = p.parse_args(argv)
    if not args.no_nominal:
        nominal()
    if args.seeds:
        seed_spread(args.seeds)
    if args.table:
        campaign(args.table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
