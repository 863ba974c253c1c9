"""Fault injection on whole runs: results whole and exclusive, nothing left behind.

Each test gives the run a private TMPDIR and checks it is empty afterwards:
FMPy's extracted FMU folders (``rpo-fmu-*``, about 1.2 MB each) and the
``.ssp`` extraction (``rpo-ssp-*``) must be gone however the run ended.
"""

from __future__ import annotations

import errno
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import rpo
from rpo.systems import cli
from rpo.systems.errors import OutputError
from rpo.systems.library import SYSTEMS

pytestmark = pytest.mark.fmu

FREE_DRIFT = SYSTEMS / "free_drift.ssd"
LONG = "100000"  # [s] simulated: far longer than any of these tests lets a run go


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """A TMPDIR of the test's own, for this process and the runs it starts."""
    folder = tmp_path / "tmpdir"
    folder.mkdir()
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.fixture(scope="module")
def free_drift_ssp(shipped, tmp_path_factory):
    """The free drift as a self-contained .ssp (its FMU extracted again by every run)."""
    shipped("free_drift")
    return rpo.export("free_drift", tmp_path_factory.mktemp("ssp") / "free_drift.ssp")


def default_sigint() -> None:
    """In the child: Ctrl-C as an interactive shell delivers it.

    A suite started as a background job inherits SIGINT ignored, and a Python
    started with SIGINT ignored never installs its KeyboardInterrupt handler.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(system, out: Path, *extra, **popen):
    popen.setdefault("preexec_fn", default_sigint)
    return subprocess.Popen([sys.executable, "-m", "rpo.systems.cli", "run", str(system), "--stop-time", LONG,
                             "--out", str(out), "--no-progress", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def wait_for_rows(csv: Path, rows: int, proc, timeout: float = 90.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if csv.is_file() and csv.read_bytes().count(b"\n") > rows:
            return
        if proc.poll() is not None:
            raise AssertionError(f"the run ended early: {proc.communicate()}")
        time.sleep(0.2)
    raise AssertionError(f"{csv} did not reach {rows} rows in {timeout} s")


def assert_whole_csv(csv: Path) -> int:
    """Every line ends in a newline and holds as many numbers as the header has columns."""
    text = csv.read_text()
    assert text.endswith("\n"), repr(text[-80:])
    header, *rows = text.splitlines()
    n = header.count(",") + 1
    assert rows and all(len(r.split(",")) == n for r in rows)
    t = np.array([float(r.split(",", 1)[0]) for r in rows])
    assert np.all(np.diff(t) > 0)
    return len(rows)


def stderr_errors(stderr: str) -> list[str]:
    assert "Traceback" not in stderr, stderr
    return [line for line in stderr.splitlines() if line.startswith("rpo: ")
            and not line.startswith("rpo: running")]


@pytest.mark.parametrize("signum, code, line", [
    (signal.SIGTERM, 143, "rpo: terminated by SIGTERM (results so far are on disk)"),
    (signal.SIGINT, 130, "rpo: interrupted (results so far are on disk)")], ids=["SIGTERM", "SIGINT"])
def test_a_signal_mid_run_keeps_whole_lines_and_removes_every_temporary_folder(free_drift_ssp, tmp_path,
                                                                               private_tmp, signum, code, line):
    out = tmp_path / "out"
    proc = start(free_drift_ssp, out)
    try:
        wait_for_rows(out / "results.csv", 50, proc)
        assert {p.name[:8] for p in private_tmp.iterdir()} == {"rpo-ssp-", "rpo-fmu-"}  # the run holds both
        proc.send_signal(signum)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == code, stderr
    assert stderr_errors(stderr) == [line]
    assert assert_whole_csv(out / "results.csv") > 50
    assert list(private_tmp.iterdir()) == []


def test_a_file_size_limit_mid_run_keeps_whole_lines_and_ends_in_one_line(shipped, tmp_path, private_tmp):
    shipped("free_drift")
    limit = 1 << 20  # [bytes] above the largest file extracted from the FMU (its 350 kB binary)
    out = tmp_path / "out"

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = start(FREE_DRIFT, out, preexec_fn=limited)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2, stderr
    errors = stderr_errors(stderr)
    assert len(errors) == 1 and errors[0].startswith("rpo: error: ") and "results.csv" in errors[0]
    assert "EFBIG" in errors[0] and "whole lines" in errors[0]
    csv = out / "results.csv"
    rows = assert_whole_csv(csv)
    assert csv.stat().st_size <= limit and rows > 100
    assert list(private_tmp.iterdir()) == []


def test_a_second_run_into_a_folder_in_use_is_refused_in_one_line(shipped, tmp_path, private_tmp):
    shipped("free_drift")
    out = tmp_path / "out"
    first = start(FREE_DRIFT, out)
    try:
        wait_for_rows(out / "results.csv", 20, first)
        second = subprocess.run([sys.executable, "-m", "rpo.systems.cli", "run", str(FREE_DRIFT), "--stop-time",
                                 "10", "--out", str(out), "--no-progress"], capture_output=True, text=True,
                                timeout=120)
        with pytest.raises(OutputError, match=rf"in use by another run \(pid {first.pid}\)"):
            rpo.run("free_drift", stop_time=10.0, out=out)
        assert first.poll() is None  # the first run went on undisturbed
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=60)
    finally:
        first.kill()
    assert second.returncode == 2
    assert stderr_errors(second.stderr) == [f"rpo: error: {out}: in use by another run (pid {first.pid}); wait "
                                            "for it or choose another output folder"]
    assert_whole_csv(out / "results.csv")  # the first run's rows alone: no interleaving
    rpo.run("free_drift", stop_time=1.0, out=out)  # free again once the first has ended


def test_links_planted_in_the_output_folder_are_replaced_not_followed(shipped, tmp_path):
    shipped("free_drift")
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    victim.write_text("keep")
    for name in ("results.csv", "summary.json", "summary.txt", "free_drift.png"):
        (out / name).symlink_to(victim)
    result = rpo.run("free_drift", stop_time=5.0, out=out)
    assert victim.read_text() == "keep"
    for name in ("results.csv", "summary.json", "summary.txt", "free_drift.png"):
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 0, name
    assert result.summary["simulated_time"] == 5.0


def test_a_full_disk_mid_run_keeps_whole_lines_and_ends_in_one_line(shipped, tmp_path, monkeypatch, capsys):
    shipped("free_drift")
    out = tmp_path / "out"
    real, budget = os.write, [200_000]  # [bytes] of results.csv before the disk is "full"

    def write(fd, data):
        if not os.readlink(f"/proc/self/fd/{fd}").endswith("results.csv"):
            return real(fd, data)
        if budget[0] <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = real(fd, bytes(data[:budget[0]]))
        budget[0] -= n
        return n

    def no_helper(*args):  # os.write is patched in this process only: rows written here
        raise OSError(errno.EAGAIN, "no helper process in this test")

    # the helper process's own failed write is the file-size-limit test above
    monkeypatch.setattr("rpo.systems.master.observers.HelperWriter", no_helper)
    monkeypatch.setattr(os, "write", write)
    code = cli.main(["run", str(FREE_DRIFT), "--stop-time", "50", "--out", str(out), "--no-progress"])
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert code == 2
    assert [e for e in stderr_errors(err) if "error" in e] == [err.splitlines()[-1]]
    assert "No space left on device (ENOSPC)" in err
    assert assert_whole_csv(out / "results.csv") > 100 and (out / "results.csv").stat().st_size <= 200_000
    assert not (out / "summary.json").exists()  # no report on a failed run


def test_with_an_output_folder_samples_come_from_the_writer_as_the_file_reads_back(shipped, tmp_path):
    from rpo.systems.master.observers import read_results
    from rpo.systems.master.options import RunOptions
    from rpo.systems.master.run import simulate_system

    structure = shipped("free_drift")
    on_disk = simulate_system(structure, RunOptions(stop_time=20.0, out_dir=tmp_path))
    assert on_disk.memory is not None  # the writer's copy: the file is not parsed again
    back = read_results(on_disk.csv_path)
    in_memory = simulate_system(structure, RunOptions(stop_time=20.0))
    assert on_disk.samples.dtype == back.dtype == in_memory.samples.dtype and len(on_disk.samples) == 201
    for name in in_memory.samples.dtype.names:
        np.testing.assert_array_equal(on_disk.samples[name], back[name], err_msg=name)
        np.testing.assert_array_equal(on_disk.samples[name], in_memory.samples[name], err_msg=name)


def test_a_run_longer_than_the_writers_copy_keeps_nothing_and_reads_the_file_back(shipped, tmp_path, monkeypatch):
    from rpo.systems.master import observers
    from rpo.systems.master.options import RunOptions
    from rpo.systems.master.run import simulate_system

    structure = shipped("free_drift")
    in_memory = simulate_system(structure, RunOptions(stop_time=20.0))
    row = 8 * len(in_memory.samples.dtype.names)
    monkeypatch.setattr(observers, "MIRROR_BYTES", 100 * row)  # 100 rows of the 201
    on_disk = simulate_system(structure, RunOptions(stop_time=20.0, out_dir=tmp_path))
    assert on_disk.memory is None  # dropped at the bound: memory stays bounded however long
    assert len(on_disk.samples) == 201
    for name in in_memory.samples.dtype.names:
        np.testing.assert_array_equal(on_disk.samples[name], in_memory.samples[name], err_msg=name)


def test_a_failed_load_leaves_no_temporary_folder(shipped, tmp_path, private_tmp, monkeypatch):
    from rpo.systems.master import slaves

    structure = shipped("free_drift")

    def no_library(**kwargs):
        raise OSError("cannot open shared object file")  # what FMPy raises for a missing/wrong binary

    monkeypatch.setattr(slaves, "FMU2Slave", no_library)
    with pytest.raises(OSError, match="shared object"):
        rpo.run(structure, stop_time=1.0, out=tmp_path / "out")
    assert list(private_tmp.iterdir()) == []
