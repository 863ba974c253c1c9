"""Campaigns on a LocalCluster: the table, determinism, resume, a worker killed mid-run."""

from __future__ import annotations

import os
import shutil
import signal
import threading
import time
from pathlib import Path

import pytest

from rpo.fmus.locations import fmu_dir
from rpo.systems.campaign import CampaignError, CampaignOptions, read_table, rerun, run_campaign
from rpo.systems.campaign.runner import READBACK

pytestmark = pytest.mark.fmu
TINY = Path(__file__).resolve().parent / "free_drift_tiny.toml"
VOLATILE = ("wall_time", "worker")  # the only columns that may differ between two runs of a campaign


def _stable(table):
    return [{k: v for k, v in row.items() if k not in VOLATILE} for row in table.to_pylist()]


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory):
    out = tmp_path_factory.mktemp("two") / "tiny"
    path = run_campaign(TINY, CampaignOptions(out=out, workers=2, progress=False))
    return out, *read_table(path)


def test_local_cluster_campaign_gives_one_row_per_run(two_workers):
    out, table, meta = two_workers
    rows = table.to_pylist()
    assert [r["index"] for r in rows] == list(range(8)) and not (out / "parts").exists()
    assert [r["status"] for r in rows] == ["ok"] * 7 + ["failed"]  # run 7: ecc = 1.5, refused by the FMU
    assert "ecc must be <= 0.9" in rows[7]["reason"] and rows[7]["final_range"] is None
    for r in rows[:7]:
        assert all(r[READBACK + c] == r[c] for c in meta["dispersed"])
        assert r["passed"] == (16.5 <= r["final_range"] <= 19.5) == r["pass:final_range"]
        assert r["reason"] == ("" if r["passed"] else r["reason"]) and r["command"].startswith("rpo run free_drift")
    assert 0 < sum(r["passed"] for r in rows) < 7  # the criterion separates the runs
    assert meta["metrics"] == ["final_range", "max_x"] and "dynamics.q_TH0[4]" in meta["dispersed"]
    assert (out / "campaign.toml").read_text() == TINY.read_text()
    snapshot = sorted(p.name for p in (out / "fmus").glob("*.fmu"))
    assert "RpoDynamics.fmu" in snapshot and snapshot == sorted(p.name for p in fmu_dir().glob("*.fmu"))


def test_one_and_two_workers_give_the_same_table(two_workers, tmp_path):
    _, table2, _ = two_workers
    # --keep csv as well: recording every output (not only the metrics' columns) changes nothing
    options = CampaignOptions(out=tmp_path / "one", workers=1, progress=False, keep="csv")
    table1, _ = read_table(run_campaign(TINY, options))
    assert _stable(table1) == _stable(table2)
    assert sorted(p.parent.name for p in (tmp_path / "one" / "runs").glob("*/results.csv")) == \
        [f"{i:05d}" for i in range(8)]


def test_resume_runs_only_the_missing_runs(two_workers, tmp_path):
    import pyarrow.parquet as pq

    src, full, _ = two_workers
    out = tmp_path / "tiny"
    shutil.copytree(src, out)
    # as after Ctrl-C: runs 0-4 merged, run 5 as a part, runs 6 and 7 never finished
    pq.write_table(full.slice(0, 5), out / "campaign.parquet")
    (out / "parts").mkdir()
    pq.write_table(full.slice(5, 1), out / "parts" / "run-000005.parquet")
    with pytest.raises(CampaignError, match="already holds campaign 'free_drift_tiny': --resume"):
        run_campaign(TINY, CampaignOptions(out=out, workers=1, progress=False))
    resumed, _ = read_table(run_campaign(TINY, CampaignOptions(out=out, workers=1, progress=False, resume=True)))
    assert resumed.slice(0, 6).to_pylist() == full.slice(0, 6).to_pylist()  # wall_time too: not run again
    assert _stable(resumed) == _stable(full)
    assert resumed.column("worker").to_pylist()[6:] != full.column("worker").to_pylist()[6:]


def test_a_worker_killed_mid_run_loses_only_that_run(tmp_path):
    from distributed import Client, LocalCluster

    slow = tmp_path / "slow.toml"  # ~1 s a run, so that a kill finds a run in progress
    slow.write_text(TINY.read_text().replace("stop_time = 10.0", "stop_time = 200.0"))
    out, killed = tmp_path / "slow", []

    def kill_one(client):
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not list((out / "parts").glob("run-*.parquet")):
            time.sleep(0.05)
        busy = None
        while busy is None and time.monotonic() < deadline:  # a worker holding a run right now
            busy = next(((w, k) for w, k in client.processing().items() if k), None)
            time.sleep(0.01)
        worker, keys = busy
        pid = client.run(os.getpid, workers=[worker])[worker]
        running = [int(str(k).rsplit("-", 1)[1]) for k in keys]
        os.kill(pid, signal.SIGKILL)
        # mid-run: the runs it held had not finished
        killed.append((pid, [i for i in running if not (out / "parts" / f"run-{i:06d}.parquet").exists()]))

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        killer = threading.Thread(target=kill_one, args=(client,))
        killer.start()
        path = run_campaign(slow, CampaignOptions(out=out, scheduler=cluster.scheduler_address, progress=False))
        killer.join()
    rows = read_table(path)[0].to_pylist()
    (pid, lost), = killed
    assert lost and [r["index"] for r in rows] == list(range(8))
    assert [r["status"] for r in rows] == ["ok"] * 7 + ["failed"], [r["reason"] for r in rows]
    # the runs it lost ran again on another worker (or on its replacement)
    assert all(rows[i]["worker"].split(":")[1] != str(pid) for i in lost)


def test_rerun_repeats_a_case_here_and_prints_its_rpo_run_line(two_workers, capsys):
    from rpo.systems.cli import main

    out, table, _ = two_workers
    assert main(["campaign", str(TINY), "--out", str(out), "--rerun", "3"]) == 0
    row = table.to_pylist()[3]
    assert capsys.readouterr().out.strip() == row["command"]
    assert (out / "rerun-3" / "results.csv").is_file()
    assert read_table(out)[0].to_pylist()[3] == row  # the campaign's table is left as it was
    again = rerun(TINY, 3, out)  # the same case, here: the same row
    assert {k: again[k] for k in row if k not in VOLATILE} == {k: v for k, v in row.items() if k not in VOLATILE}
    # the line itself repeats the run: the drawn start position is what rpo run would set
    assert f"dynamics.r_TC_H0={row['dynamics.r_TC_H0[1]']!r},{row['dynamics.r_TC_H0[2]']!r}," in row["command"]


def test_a_run_whose_result_was_lost_with_its_worker_is_waited_for_again(monkeypatch):
    """A run that finished on a worker killed before its row was fetched is yielded by ``as_completed``
    but reads "lost" (CI once recorded it as "worker lost: NoneType: None"); the scheduler runs it again."""
    import distributed

    from rpo.systems.campaign import execute

    class FakeFuture:
        def __init__(self, statuses, result):
            self.statuses, self._result = list(statuses), result

        @property
        def status(self):
            return self.statuses[0]

        def result(self):
            return self._result

        def exception(self):
            return RuntimeError("died on every retry")

    class FakeCompleted:  # yields each future in turn; a re-added one comes back with its next status
        def __init__(self, futures):
            self.queue = list(futures)

        def __iter__(self):
            while self.queue:
                yield self.queue.pop(0)

        def add(self, future):
            future.statuses.pop(0)
            self.queue.append(future)

    lost_then_done = FakeFuture(["lost", "pending", "finished"], {"index": 0, "status": "ok"})
    failed = FakeFuture(["error"], None)
    submitted = iter([lost_then_done, failed])

    class FakeClient:
        def submit(self, *args, **kwargs):
            return next(submitted)

    monkeypatch.setattr(distributed, "as_completed", FakeCompleted)
    monkeypatch.setattr(execute, "blank_row", lambda case, campaign, status, reason: {"index": case["index"],
                                                                                       "status": status,
                                                                                       "reason": reason})
    rows = []
    campaign = type("C", (), {"timeout": 10.0, "name": "c"})()
    execute._dispatch(FakeClient(), [{"index": 0}, {"index": 1}], campaign, Path("."), False, rows.append)
    assert rows == [{"index": 1, "status": "failed", "reason": "worker lost: RuntimeError: died on every retry"},
                    {"index": 0, "status": "ok"}]
