"""The output folder: exclusive, fresh files, whole lines, atomic writes (rpo.systems.outputs)."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

from rpo.systems.errors import OutputError
from rpo.systems.master.observers import CsvWriter, read_results
from rpo.systems.outputs import LOCK_NAME, LineWriter, claim, create_fresh, write_atomic


def test_a_folder_in_use_by_another_thread_is_refused(tmp_path):
    refused = []

    def second():
        try:
            with claim(tmp_path):
                refused.append(False)
        except OutputError as exc:
            refused.append(str(exc))

    with claim(tmp_path):
        with claim(tmp_path):  # the same thread re-enters (rpo.run holds it over simulate_system)
            pass
        t = threading.Thread(target=second)
        t.start()
        t.join()
    assert "in use by another run" in refused[0] and "\n" not in refused[0]
    with claim(tmp_path):  # released by the exit of the outer claim
        pass


def test_a_folder_in_use_by_another_process_is_refused_and_a_killed_holder_blocks_nothing(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", (
        "import os, sys, time\nfrom rpo.systems.outputs import claim\n"
        f"with claim({str(tmp_path)!r}):\n    print('held', flush=True)\n    time.sleep(60)\n")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(OutputError, match=rf"in use by another run \(pid {holder.pid}\)"):
            with claim(tmp_path):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)  # no clean-up runs: the kernel drops the flock
        holder.wait(timeout=30)
    assert (tmp_path / LOCK_NAME).exists()  # the stale file stays ...
    with claim(tmp_path):  # ... and blocks nothing
        pass


def test_a_link_as_lock_file_is_refused(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("keep")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / LOCK_NAME).symlink_to(victim)
    with pytest.raises(OutputError, match="is a symbolic link"):
        with claim(tmp_path / "out"):
            pass
    assert victim.read_text() == "keep"


def test_create_fresh_removes_a_link_instead_of_following_it(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    link = tmp_path / "results.csv"
    link.symlink_to(victim)
    os.close(create_fresh(link))
    assert not link.is_symlink() and link.stat().st_size == 0
    assert victim.read_text() == "keep"


def _failing_write(monkeypatch, after_bytes: int, code: int):
    """os.write that writes up to ``after_bytes`` in all, short, then fails with ``code``."""
    real, written = os.write, [0]

    def write(fd, data):
        room = after_bytes - written[0]
        if room <= 0:
            raise OSError(code, os.strerror(code))
        n = real(fd, bytes(data[:room]))
        written[0] += n
        return n

    monkeypatch.setattr(os, "write", write)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EFBIG])
def test_a_failed_write_cuts_the_file_back_to_whole_lines(tmp_path, monkeypatch, code):
    path = tmp_path / "results.csv"
    lines = LineWriter(path)
    _failing_write(monkeypatch, after_bytes=25, code=code)  # the third line is cut after 5 of its bytes
    lines.write("0123456789\n")
    lines.write("abcdefghij\n")
    with pytest.raises(OutputError) as info:
        lines.write("ABCDEFGHIJ\n", "the row at t=2 s")
    lines.close()
    monkeypatch.undo()
    assert path.read_text() == "0123456789\nabcdefghij\n"
    msg = str(info.value)
    assert errno.errorcode[code] in msg and "the row at t=2 s" in msg and "2 whole lines" in msg and "\n" not in msg


def test_write_atomic_replaces_a_link_and_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    victim = tmp_path / "victim.json"
    victim.write_text("keep")
    target = tmp_path / "summary.json"
    target.symlink_to(victim)
    write_atomic(target, '{"a": 1}\n')
    assert not target.is_symlink() and target.read_text() == '{"a": 1}\n' and victim.read_text() == "keep"

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError, match="No space left"):
        write_atomic(target, '{"a": 2, "half": ')
    monkeypatch.undo()
    assert target.read_text() == '{"a": 1}\n'  # the old whole file, not a partial new one
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json", "victim.json"]  # no temporary left


def test_results_read_back_bit_for_bit_and_a_replaced_file_is_refused(tmp_path):
    csv = CsvWriter(tmp_path / "results.csv")
    rows = [(0.0, [1.0 / 3.0, True, -2.5e-300]), (0.1, [np.nextafter(1.0, 2.0), False, float("nan")])]
    csv.on_start(["a.x", "a.flag", "b.y[1]"], 0.0, 0.1)
    for t, row in rows:
        csv.on_sample(t, row)
    csv.on_finish(True)
    back = read_results(csv.path, csv.stamp)
    assert back.dtype.names == ("time", "a.x", "a.flag", "b.y[1]")
    assert back["a.x"][0] == 1.0 / 3.0 and back["b.y[1]"][0] == -2.5e-300 and back["a.x"][1] == np.nextafter(1.0, 2.0)
    assert list(back["a.flag"]) == [1.0, 0.0] and np.isnan(back["b.y[1]"][1])
    write_atomic(csv.path, '"time","a.x"\n0.0,7.0\n')  # another run replaced it
    with pytest.raises(OutputError, match="changed or removed since the run"):
        read_results(csv.path, csv.stamp)
