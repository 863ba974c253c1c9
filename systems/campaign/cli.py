"""``rpo campaign FILE``: the command line of dispersion campaigns."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """Add the ``campaign`` command to the ``rpo`` sub-parsers."""
    p = sub.add_parser("campaign", help="run a dispersion campaign (TOML file) on Dask; see docs/campaigns.md",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("file", type=Path, help="the campaign file (TOML) or a shipped campaign's name "
                   "(proximity_dispersions, estimator_envelope)")
    p.add_argument("--runs", type=int, default=None, help="number of runs (default: the file's)")
    p.add_argument("--out", type=Path, default=None, help="campaign folder (default out/campaigns/<name>)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use an existing Dask cluster, e.g. tcp://host:8786 (see docs/campaigns.md)")
    p.add_argument("--resume", action="store_true", help="continue the campaign in --out, skipping finished runs")
    p.add_argument("--rerun", type=int, default=None, metavar="K",
                   help="repeat run K here (files in <out>/rerun-K/) and print its rpo run line")
    p.add_argument("--keep", choices=("summary", "csv", "all"), default="summary",
                   help="per-run folders: none (the table only), results.csv, or the report's files too")
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.set_defaults(func=_cmd_campaign)

    p = sub.add_parser("campaign-report", help="write report.md and figures for an existing campaign folder")
    p.add_argument("folder", type=Path, help="the campaign's folder (holding campaign.parquet or parts/)")
    p.add_argument("--campaign-file", default=None, help="the campaign file named in the rerun commands")
    p.add_argument("--worst", type=int, default=10, help="worst cases listed (default 10)")
    p.set_defaults(func=_cmd_report)


def _cmd_campaign(args) -> int:
    from rpo.systems.campaign.execute import CampaignOptions, rerun, run_campaign
    from rpo.systems.campaign.shipped import campaign_file
    from rpo.systems.campaign.table import read_table

    given, args.file = args.file, campaign_file(args.file)  # a shipped name (proximity_dispersions) or a file
    if args.rerun is not None:
        row = rerun(args.file, args.rerun, args.out, args.runs)
        print(row["command"])
        print(f"rpo campaign: run {args.rerun}: {row['status']}, passed={row['passed']}"
              + (f": {row['reason']}" if row["reason"] else ""), file=sys.stderr)
        return 0 if row["status"] == "ok" else 1
    options = CampaignOptions(runs=args.runs, out=args.out, workers=args.workers, scheduler=args.scheduler,
                              resume=args.resume, keep=args.keep, progress=not args.no_progress)
    path = run_campaign(args.file, options)
    table, _ = read_table(path)
    status, passed = table.column("status").to_pylist(), table.column("passed").to_pylist()
    print(f"rpo campaign: {len(status)} runs: {status.count('ok')} ok, {status.count('failed')} failed, "
          f"{status.count('timeout')} timeout; {sum(passed)} passed; table {path}")
    from rpo.systems.campaign.report import write_report

    print(f"rpo campaign: report {write_report(path.parent, given)}")
    return 0


def _cmd_report(args) -> int:
    from rpo.systems.campaign.report import write_report

    print(f"rpo: wrote {write_report(args.folder, args.campaign_file, args.worst)}")
    return 0
