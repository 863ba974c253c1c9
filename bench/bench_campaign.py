"""Campaign throughput on Dask: serial vs a 2-worker LocalCluster, per-run overhead, worker memory.

Not a test: run it by hand on an otherwise idle machine and read the ratios.

    .venv/bin/python bench/bench_campaign.py [--runs 40] [--stop-time 1200] [--memory-runs 100]

1. ``--runs`` short free-drift runs (each ``--stop-time`` s of simulated time), once serially in
   this process (``run_case`` in a loop: the same code a worker runs, no Dask) and once on a
   2-worker ``LocalCluster`` (one process per worker), cold (each worker's first run starts its
   run process) and warm. Ratio: serial / cluster wall time (target >= 1.8 on 2 cores). The
   CPU time of both (workers, run processes, scheduler and client included) gives the ratio the
   same machine would show idle: on a shared machine the wall times measure the neighbours.
   Dask adds ~0.05-0.1 s of CPU per run (scheduler, workers, the run process's round trip), so
   the ratio needs runs of a few seconds: measured 1.96x (CPU projection) with 1200 s free-drift
   runs (2.2 s CPU each), 1.53x with 300 s runs (0.47 s CPU each).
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


def _cluster_cpu(client) -> float:
    """CPU time [s] used so far by the workers, their run processes (live and ended) and this process."""
    import psutil

    def cpu() -> float:
        me = psutil.Process()
        total = 0.0
        for p in [me, *me.children(recursive=True)]:
            t = p.cpu_times()
            total += t.user + t.system + t.children_user + t.children_system  # replaced run processes too
        return total

    return sum(client.run(cpu).values()) + time.process_time()  # this process: the scheduler and the client


def _serial(todo: list[dict]) -> tuple[float, float, list[dict]]:
    """Wall and CPU time [s] of running the cases one after the other in this process, and the rows."""
    from rpo.systems.campaign.runner import run_case

    t0, c0 = time.perf_counter(), time.process_time()
    rows = [run_case(c) for c in todo]
    return time.perf_counter() - t0, time.process_time() - c0, rows


def _check(rows: list[dict], what: str) -> None:
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        sys.exit(f"bench: {len(bad)} {what} run(s) failed, e.g. run {bad[0]['index']}: {bad[0]['reason']}")


def _speed_up(client, short: list[dict], timeout: float, serial: tuple[float, float], workers: int) -> None:
    """Phase 1 on the cluster: cold, then warm; wall-time ratios and the CPU-time projection."""
    t_cold, rows = _on_cluster(client, short, timeout)  # each worker's first run starts its run process
    _check(rows, "cluster")
    c0 = _cluster_cpu(client)
    t_warm, rows = _on_cluster(client, short, timeout)
    cpu = _cluster_cpu(client) - c0
    _check(rows, "cluster")
    t_serial, cpu_serial = serial
    print(f"cluster ({workers} workers): {len(short)} runs in {t_cold:.2f} s cold (run processes starting), "
          f"{t_warm:.2f} s warm")
    print(f"  speed-up serial / cluster: {t_serial / t_warm:.2f}x warm, {t_serial / t_cold:.2f}x cold "
          f"(target >= 1.8x)")
    # on a busy machine the wall times measure the neighbours; CPU time does not: with the cores to
    # itself the cluster would take (its CPU time) / cores, the serial run its CPU time
    cores = min(workers, os.cpu_count() or 1)
    print(f"  CPU time: serial {cpu_serial:.1f} s, cluster {cpu:.1f} s (workers, run processes, scheduler, "
          f"client); on {cores} idle cores: {cpu_serial / (cpu / cores):.2f}x")


def _memory(client, many: list[dict], timeout: float) -> None:
    """Phase 3: resident memory of each worker every tenth of ``many`` runs."""
    rss = []
    for k in range(10):
        chunk = many[k * len(many) // 10:(k + 1) * len(many) // 10]
        _check(_on_cluster(client, chunk, timeout)[1], "memory")
        rss.append(_worker_rss(client))
    for w, first in rss[0].items():
        trace = [r[w] for r in rss]
        print(f"worker memory over {len(many)} runs, {w}: " + " ".join(f"{m:.0f}" for m in trace)
              + f" MiB; last / after the first tenth: {trace[-1] / first:.2f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=40)
    p.add_argument("--stop-time", type=float, default=1200.0,
                   help="simulated time of a short run [s] (free_drift's own stop time)")
    p.add_argument("--memory-runs", type=int, default=100)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)

    import logging

    from distributed import Client, LocalCluster

    # the wall-time ratios mean something only on an idle machine: say how busy it was
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        short, timeout = _cases(folder, args.runs, args.stop_time)
        tiny, _ = _cases(folder, args.runs, 0.1)
        many, _ = _cases(folder, args.memory_runs, 10.0)
        _serial(short[:1])  # warm this process (imports, FMU extraction) as the workers are warmed below
        t_serial, cpu_serial, rows = _serial(short)
        _check(rows, "serial")
        print(f"serial: {args.runs} runs of {args.stop_time:g} s in {t_serial:.2f} s "
              f"(median run {statistics.median(r['wall_time'] for r in rows):.3f} s)")
        t0 = time.perf_counter()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            client.wait_for_workers(args.workers)
            print(f"cluster start-up: {time.perf_counter() - t0:.2f} s")
            _speed_up(client, short, timeout, (t_serial, cpu_serial), args.workers)
            c0 = _cluster_cpu(client)
            t_tiny, rows = _on_cluster(client, tiny, timeout)
            cpu_tiny = (_cluster_cpu(client) - c0) / len(tiny)
            _check(rows, "tiny")
            inside = statistics.median(r["wall_time"] for r in rows)
            print(f"per-run overhead: {t_tiny * args.workers / len(tiny):.3f} s per run (dispatch + FMU instantiate "
                  f"+ one 0.1 s step; target <= 0.5 s), of which {inside:.3f} s inside the run "
                  f"(rpo.run: instantiate to free); CPU {cpu_tiny:.3f} s per run, all processes")
            _memory(client, many, timeout)
    print(f"machine: load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
