"""The Dask task of one run, and the run process it drives.

A Dask worker runs tasks in a thread pool, and pythonfmu FMUs must be
driven from a process's main thread (from another thread the heap is
corrupted at exit). So the task never touches an FMU: it hands the case to
a long-lived child, ``python -m rpo.systems.campaign.worker``, that runs it
in its main thread (:mod:`~rpo.systems.campaign.worker`). The child also
gives the per-run timeout a clean meaning: on timeout it is killed (nothing
of the run can linger in the worker) and the next run starts a new one.
"""

from __future__ import annotations

import hashlib
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Mapping

from rpo.systems.campaign.runner import blank_row, campaign_of

__all__ = ["RunProcess", "run_task", "materialise_fmus", "MAX_RUNS_PER_PROCESS"]

# a fresh run process after this many runs: keeps worker memory flat over thousands of runs
# (each run re-executes the FMU scripts in the shared interpreter) for ~1 s of start-up per 50 runs
MAX_RUNS_PER_PROCESS = 50
_local = threading.local()


class RunProcess:
    """One ``rpo.systems.campaign.worker`` child; runs cases one at a time.

    Parameters
    ----------
    log : Path, optional
        File for the child's stderr (FMU logs, warnings); default discarded.
    """

    def __init__(self, log: Path | None = None) -> None:
        self.log = log
        self.proc: subprocess.Popen | None = None
        self.runs = 0

    def _start(self) -> None:
        stderr = open(self.log, "ab") if self.log is not None else subprocess.DEVNULL
        try:
            self.proc = subprocess.Popen([sys.executable, "-m", "rpo.systems.campaign.worker"],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr,
                                         text=True, bufsize=1)
        finally:
            if stderr is not subprocess.DEVNULL:
                stderr.close()
        self.runs = 0

    def run(self, case: Mapping[str, Any], timeout: float) -> dict[str, Any]:
        """Run one case; a timeout or a dead child gives a failed row, never an exception.

        Parameters
        ----------
        case : mapping
            As :func:`~rpo.systems.campaign.runner.run_case` takes it.
        timeout : float
            Wall-clock limit of the run [s].
        """
        if self.proc is None or self.proc.poll() is not None or self.runs >= MAX_RUNS_PER_PROCESS:
            self.close()
            self._start()
        self.runs += 1
        t0 = time.perf_counter()
        try:
            self.proc.stdin.write(json.dumps(case) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass  # the child died at start-up: reported below with its exit status
        line = self._read_line(t0 + timeout)
        wall = time.perf_counter() - t0
        if line:
            return json.loads(line)
        campaign = campaign_of(case)
        if line is None:
            self.kill()
            return blank_row(case, campaign, "timeout", f"timeout: no result after {timeout:g} s (run killed)", wall)
        code = self.proc.wait()
        self.proc = None
        how = f"signal {-code}" if code < 0 else f"exit status {code}"
        return blank_row(case, campaign, "failed", f"the run process died ({how}) during the run", wall)

    def _read_line(self, deadline: float) -> str | None:
        """The child's answer: a line, "" at end of file, None at the deadline."""
        out = self.proc.stdout
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            ready, _, _ = select.select([out], [], [], min(left, 1.0))
            if ready:
                return out.readline()

    def kill(self) -> None:
        """Kill the child at once (a timed-out run)."""
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None

    def close(self) -> None:
        """Let the child finish (stdin closed), killing it if it does not within 10 s."""
        if self.proc is None:
            return
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        self.proc = None


def run_task(case: Mapping[str, Any], timeout: float, fmus: Mapping[str, bytes] | None = None) -> dict[str, Any]:
    """The Dask task: run one case in this thread's run process.

    Parameters
    ----------
    case : mapping
        The case (see :func:`~rpo.systems.campaign.runner.run_case`).
    timeout : float
        Per-run wall-clock limit [s].
    fmus : mapping, optional
        FMU file name -> bytes, for workers that do not share the driver's
        file system (``--scheduler``); written once per machine.
    """
    if fmus is not None:
        case = {**case, "fmu_dir": str(materialise_fmus(fmus))}
    proc = getattr(_local, "proc", None)
    if proc is None:
        proc = _local.proc = RunProcess(_log_path(case))
    # the Dask worker process, not its run process (replaced every 50 runs): which worker ran it
    return {**proc.run(case, timeout), "worker": f"{socket.gethostname()}:{os.getpid()}"}


def _log_path(case: Mapping[str, Any]) -> Path | None:
    folder = case.get("log_dir")
    if not folder or not Path(folder).is_dir():
        return None  # a remote worker without the driver's file system
    return Path(folder) / f"{os.uname().nodename}-{os.getpid()}-{threading.get_ident() % 10000}.log"


def materialise_fmus(fmus: Mapping[str, bytes]) -> Path:
    """Write an FMU bundle to this machine's temp folder (once per content) and return the folder."""
    digest = hashlib.sha256(b"".join(k.encode() + v for k, v in sorted(fmus.items()))).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / "rpo-campaign-fmus" / digest
    if not (folder / ".complete").is_file():
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in fmus.items():
            tmp = folder / f".{name}.{os.getpid()}"
            tmp.write_bytes(data)
            os.replace(tmp, folder / name)  # workers on one machine may race: each rename is whole
        (folder / ".complete").touch()
    return folder
