"""Campaign throughput on Dask: serial vs a 2-worker LocalCluster, per-run overhead, worker memory.

Not a test: run it by hand on an otherwise idle machine and read the ratios.

    .venv/bin/python bench/bench_campaign.py [--runs 40] [--stop-time 120] [--memory-runs 100]

1. ``--runs`` short free-drift runs (each ``--stop-time`` s of simulated time), once serially in
   this process (``run_case`` in a loop: the same code a worker runs, no Dask) and once on a
   2-worker ``LocalCluster`` (one process per worker). Ratio: serial / cluster wall time
   (target >= 1.8 on 2 cores), without and with the cluster's start-up.
2. Per-run overhead: the same number of 0.1 s runs (one step: instantiate, initialise, step,
   terminate, free) on the warm cluster. Wall time x workers / runs is what a run costs besides
   its simulation: dispatch plus FMU instantiation (target <= 0.5 s); the part inside the run
   (``wall_time``, instantiate to free) is printed beside it.
3. Worker memory: ``--memory-runs`` short runs on the same cluster; the resident memory of each
   worker with its run process (psutil), every tenth of the way (target: flat, the run process
   is replaced every ``MAX_RUNS_PER_PROCESS`` runs).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

CAMPAIGN = """
[campaign]
name = "bench"
system = "free_drift"
stop_time = {stop}
output_interval = 1.0
runs = {runs}
seed = 1
timeout = 600.0

[dispersions."dynamics.r_TC_H0"]
kind = "ball"
center = [0.0, 18.0, 0.0]
radius = 1.0

[dispersions."dynamics.gyro_seed"]
kind = "seed"

[metrics.final_range]
column = "dynamics.r_TC_H"
reduce = "final"
"""


def _cases(folder: Path, runs: int, stop: float) -> tuple[list[dict], float]:
    """The cases of a free-drift campaign of ``runs`` runs, and its per-run timeout [s]."""
    from rpo.systems.campaign.execute import cases, prepare

    file = folder / f"bench_{runs}_{stop:g}.toml"
    file.write_text(CAMPAIGN.format(stop=float(stop), runs=runs))
    campaign, built = prepare(file)
    snapshot = folder / "fmus"  # as rpo campaign does: a rebuild of build/fmus/ mid-bench changes nothing
    if not snapshot.is_dir():
        shutil.copytree(built, snapshot, ignore=shutil.ignore_patterns("*.tmp", ".*"))
    return cases(campaign, folder / file.stem, snapshot), campaign.timeout


def _on_cluster(client, todo: list[dict], timeout: float) -> tuple[float, list[dict]]:
    """Submit every case, wait for all; wall time [s] and rows."""
    from distributed import wait

    from rpo.systems.campaign.process import run_task

    t0 = time.perf_counter()
    futures = [client.submit(run_task, c, timeout, None, pure=False) for c in todo]
    wait(futures)
    wall = time.perf_counter() - t0
    return wall, [f.result() for f in futures]


def _worker_rss(client) -> dict[str, float]:
    """Resident memory [MiB] of each worker process plus its children (the run process)."""
    import psutil

    def rss() -> float:
        me = psutil.Process()
        return sum(p.memory_info().rss for p in [me, *me.children(recursive=True)]) / 2**20

    return client.run(rss)


def _serial(todo: list[dict]) -> tuple[float, list[dict]]:
    from rpo.systems.campaign.runner import run_case

    t0 = time.perf_counter()
    rows = [run_case(c) for c in todo]
    return time.perf_counter() - t0, rows


def _check(rows: list[dict], what: str) -> None:
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        sys.exit(f"bench: {len(bad)} {what} run(s) failed, e.g. run {bad[0]['index']}: {bad[0]['reason']}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=40)
    p.add_argument("--stop-time", type=float, default=120.0, help="simulated time of a short run [s]")
    p.add_argument("--memory-runs", type=int, default=100)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)

    import logging

    from distributed import Client, LocalCluster

    # the ratios mean something only on an idle machine: say how busy it was
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        short, timeout = _cases(folder, args.runs, args.stop_time)
        tiny, _ = _cases(folder, args.runs, 0.1)
        many, _ = _cases(folder, args.memory_runs, 10.0)
        _serial(short[:1])  # warm this process (imports, FMU extraction) as the workers are warmed below
        t_serial, rows = _serial(short)
        _check(rows, "serial")
        per_run = statistics.median(r["wall_time"] for r in rows)
        print(f"serial: {args.runs} runs of {args.stop_time:g} s in {t_serial:.2f} s "
              f"(median run {per_run:.3f} s)")

        t0 = time.perf_counter()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            client.wait_for_workers(args.workers)
            t_start = time.perf_counter() - t0
            t_cold, rows = _on_cluster(client, short, timeout)  # each worker's first run starts its run process
            _check(rows, "cluster")
            t_cluster, rows = _on_cluster(client, short, timeout)
            _check(rows, "cluster")
            print(f"cluster ({args.workers} workers): start-up {t_start:.2f} s, {args.runs} runs in {t_cold:.2f} s "
                  f"cold (run processes starting), {t_cluster:.2f} s warm")
            print(f"  speed-up serial / cluster: {t_serial / t_cluster:.2f}x warm, {t_serial / t_cold:.2f}x cold, "
                  f"{t_serial / (t_cold + t_start):.2f}x counting the cluster start-up (target >= 1.8x)")

            t_tiny, rows = _on_cluster(client, tiny, timeout)
            _check(rows, "tiny")
            inside = statistics.median(r["wall_time"] for r in rows)
            overhead = t_tiny * args.workers / len(tiny)
            print(f"per-run overhead: {overhead:.3f} s per run (dispatch + FMU instantiate + one 0.1 s step; "
                  f"target <= 0.5 s), of which {inside:.3f} s inside the run (rpo.run: instantiate to free)")

            rss = [_worker_rss(client)]
            for k in range(10):
                chunk = many[k * len(many) // 10:(k + 1) * len(many) // 10]
                _check(_on_cluster(client, chunk, timeout)[1], "memory")
                rss.append(_worker_rss(client))
        for w, first in rss[1].items():
            trace = [r[w] for r in rss[1:]]
            print(f"worker memory over {args.memory_runs} runs, {w}: "
                  + " ".join(f"{m:.0f}" for m in trace) + f" MiB; last / after first tenth: {trace[-1] / first:.2f}")
    print(f"machine: load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
