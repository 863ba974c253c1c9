"""Run a campaign on Dask: prepare, dispatch, collect rows as they finish.

The driver (this module, in the ``rpo campaign`` process) checks the file
against the FMUs, builds them once and snapshots them into the campaign
folder, draws every run's values (:func:`~rpo.systems.campaign.dispersions.design`),
and submits one task per run (:func:`~rpo.systems.campaign.process.run_task`).
Each finished run is written at once as a Parquet part; the parts are
merged into ``campaign.parquet`` at the end, also after Ctrl-C. Dask itself
re-runs the task of a worker that died (``kill -9``) on another worker.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterator

from rpo.systems.campaign.dispersions import design, run_seed
from rpo.systems.campaign.errors import CampaignError
from rpo.systems.campaign.progress import Progress
from rpo.systems.campaign.runner import blank_row, case_folder, command_line, run_case
from rpo.systems.campaign.snapshot_check import check_snapshot
from rpo.systems.campaign.spec import Campaign, load_campaign, resolve
from rpo.systems.campaign.table import finished, merge, schema, write_part

__all__ = ["CampaignOptions", "prepare", "cases", "run_campaign", "rerun", "KEEP"]

KEEP = ("summary", "csv", "all")
_MANIFEST = "manifest.json"


@dataclass(frozen=True)
class CampaignOptions:
    """How to run a campaign (the ``rpo campaign`` options).

    Parameters
    ----------
    runs : int, optional
        Override the file's number of runs.
    out : Path, optional
        The campaign folder; default ``out/campaigns/<name>``.
    workers : int, optional
        LocalCluster worker processes; default one per core.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``).
    resume : bool
        Continue the campaign in ``out``, skipping finished runs.
    keep : {"summary", "csv", "all"}
        Per-run folders: none, ``results.csv``, or the report's files too.
    progress : bool
        Show progress (a bar on a terminal, plain lines otherwise).
    """

    runs: int | None = None
    out: Path | None = None
    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    keep: str = "summary"
    progress: bool = True


def prepare(path: str | Path, runs: int | None = None, fmu_dir: Path | None = None) -> tuple[Campaign, Path]:
    """Load a campaign file, build its FMUs and check it against them.

    Returns
    -------
    campaign : Campaign
        Resolved (dispersion columns and FMI types filled).
    fmu_dir : Path
        Where the FMUs were built.
    """
    from rpo.fmus.locations import fmu_dir as default_fmu_dir
    from rpo.systems.api import load_system
    from rpo.systems.structure import variables

    campaign = load_campaign(path)
    if runs is not None:
        if runs < 1:
            raise CampaignError(f"--runs must be >= 1, got {runs}")
        campaign = replace(campaign, runs=runs)
    folder = default_fmu_dir(fmu_dir)
    structure = load_system(campaign.system, fmu_dir=folder)  # builds missing or stale FMUs once
    return resolve(campaign, {c.name: variables(c.fmu) for c in structure.components}), folder


def cases(campaign: Campaign, folder: Path, fmu_dir: Path, keep: str = "summary",
          skip: set[int] = frozenset()) -> list[dict[str, Any]]:
    """The JSON-able case of every run not in ``skip``, in index order."""
    base = {"text": campaign.text, "base_dir": campaign.base_dir, "name": campaign.name,
            "fmu_dir": str(fmu_dir), "keep": keep, "log_dir": str(folder / "logs")}
    out = []
    for i, values in enumerate(design(campaign)):
        if i in skip:
            continue
        out.append({**base, "index": i, "seed": run_seed(campaign.seed, i), "values": values,
                    "command": command_line(campaign, values),
                    "out_dir": str(case_folder(folder, i)) if keep != "summary" else None})
    return out


def run_campaign(path: str | Path, options: CampaignOptions = CampaignOptions()) -> Path:
    """Run a campaign file and return its ``campaign.parquet``.

    Parameters
    ----------
    path : str or Path
        The campaign file (TOML, ``docs/campaigns.md``).
    options : CampaignOptions
        Runs, folder, cluster, resume, retention, progress.

    Returns
    -------
    Path
        The merged table; every finished run is in it, also after Ctrl-C
        (KeyboardInterrupt is re-raised once the table is merged).

    Raises
    ------
    CampaignError
        A bad file, a folder that holds another campaign, a bad option.
    """
    if options.keep not in KEEP:
        raise CampaignError(f"--keep must be one of {', '.join(KEEP)}, got {options.keep!r}")
    campaign, built = prepare(path, options.runs)
    folder = Path(options.out) if options.out is not None else Path("out") / "campaigns" / campaign.name
    skip = _claim(folder, campaign, options.resume)
    fmu_dir = _snapshot(built, folder)
    todo = cases(campaign, folder, fmu_dir, options.keep, skip)
    table_schema = schema(campaign)
    progress = Progress(campaign.name, campaign.runs, len(skip), enabled=options.progress)
    try:
        if todo:
            with _client(options) as client:
                progress.say(f"dashboard: {client.dashboard_link}")
                _dispatch(client, todo, campaign, fmu_dir, options.scheduler is not None,
                          lambda row: (write_part(folder, row, table_schema), progress.update(row)))
    finally:
        progress.close()
        table = merge(folder, table_schema) if (folder / "parts").is_dir() or (folder / "campaign.parquet").is_file() \
            else None
    if table is None:
        raise CampaignError(f"{folder}: no run finished")
    return table


def _dispatch(client, todo: list[dict], campaign: Campaign, fmu_dir: Path, remote: bool, on_row) -> None:
    from distributed import as_completed

    from rpo.systems.campaign.process import run_task

    # remote workers may not see this file system: ship the FMU snapshot to each once
    fmus = client.scatter({p.name: p.read_bytes() for p in fmu_dir.glob("*.fmu")}, broadcast=True) \
        if remote else None
    futures = {client.submit(run_task, case, campaign.timeout, fmus, key=f"{campaign.name}-run-{case['index']}",
                             pure=False): case for case in todo}
    try:
        done = as_completed(futures)
        for future in done:
            if future.status in ("lost", "pending"):
                # "lost": the run had finished on a worker that died before its row was fetched (CI saw
                # it once as "worker lost: NoneType: None"); the scheduler runs it again: wait once more
                done.add(future)
                continue
            case = futures.pop(future)
            if future.status == "finished":
                on_row(future.result())
            elif future.status == "error":  # the task itself failed: e.g. its worker died on every retry
                exc = future.exception()
                on_row(blank_row(case, campaign, "failed", f"worker lost: {type(exc).__name__}: {exc}"))
            else:  # cancelled from outside (the scheduler shut down)
                on_row(blank_row(case, campaign, "failed", f"worker lost: the run was {future.status}"))
    except BaseException:
        client.cancel(list(futures))  # Ctrl-C: stop what is running; finished rows are on disk
        raise


@contextmanager
def _client(options: CampaignOptions) -> Iterator[Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise CampaignError("campaigns need dask.distributed: pip install 'rpo-cosim[campaign]'") from None
    if options.scheduler:
        with Client(options.scheduler) as client:
            yield client
        return
    # processes, one single-threaded worker per core: pythonfmu shares one interpreter per process
    n = options.workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _claim(folder: Path, campaign: Campaign, resume: bool) -> set[int]:
    """Check the folder for ``--resume`` (or for a fresh start); return the finished runs."""
    manifest = folder / _MANIFEST
    if manifest.is_file():
        old = json.loads(manifest.read_text())
        if not resume:
            raise CampaignError(f"{folder} already holds campaign {old['name']!r}: "
                                f"--resume to continue it, or --out another folder")
        if old["text"] != campaign.text:
            raise CampaignError(f"{folder}: the campaign file changed since the campaign began; "
                                f"--out another folder")
        if campaign.sampling == "lhs" and old["runs"] != campaign.runs:
            raise CampaignError(f"{folder}: a Latin hypercube of {old['runs']} runs cannot resume as {campaign.runs}")
        return {i for i in finished(folder) if i < campaign.runs}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "logs").mkdir(exist_ok=True)
    (folder / "campaign.toml").write_text(campaign.text)
    manifest.write_text(json.dumps({"name": campaign.name, "runs": campaign.runs, "text": campaign.text}))
    return set()


def _snapshot(built: Path, folder: Path) -> Path:
    """Copy the FMUs into the campaign folder once: every run (and --rerun) uses exactly these."""
    target = folder / "fmus"
    if target.is_dir():
        check_snapshot(target, built)  # a resume: its FMUs must still fit the code that runs them
    else:
        tmp = folder / "fmus.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(built, tmp, ignore=shutil.ignore_patterns("*.tmp", ".*"))
        os.replace(tmp, target)
    return target


def rerun(path: str | Path, index: int, out: Path | None = None, runs: int | None = None) -> dict[str, Any]:
    """Repeat run ``index`` of a campaign here, in this process, keeping everything.

    Parameters
    ----------
    path : str or Path
        The campaign file.
    index : int
        The run (``index`` column).
    out : Path, optional
        The campaign folder (its FMU snapshot is used when present); the
        run's files go to ``<out>/rerun-<index>/``.
    runs : int, optional
        The ``--runs`` the campaign ran with (matters for a Latin hypercube).

    Returns
    -------
    dict
        The run's row, as in the table.
    """
    campaign, built = prepare(path, runs)
    if not 0 <= index < campaign.runs:
        raise CampaignError(f"--rerun {index}: the campaign has runs 0 .. {campaign.runs - 1}")
    folder = Path(out) if out is not None else Path("out") / "campaigns" / campaign.name
    fmu_dir = folder / "fmus" if (folder / "fmus").is_dir() else built
    if fmu_dir != built:
        check_snapshot(fmu_dir, built)
    case = cases(campaign, folder, fmu_dir, "all", set(range(campaign.runs)) - {index})[0]
    case["out_dir"] = str(folder / f"rerun-{index}")
    return run_case(case)
