"""Progress of a run: a live bar on a terminal, plain lines in a log file.

A ``tqdm`` bar redraws itself with ``\\r`` several times a second; written
to a file or a pipe (CI logs, ``nohup``, a batch job) those updates pile up
into one enormous line. Off a terminal the run reports instead one plain
line each time it passes another tenth of its simulated time.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from rpo.systems.master.observers import Observer, ProgressBar

__all__ = ["ProgressLines", "progress_observer"]


class ProgressLines(Observer):
    """One line per tenth of the simulated time, no ``\\r``.

    Parameters
    ----------
    label : str
        The run's name, first on each line.
    stream : file, optional
        Where the lines go; default ``sys.stderr`` (looked up at start).
    steps : int
        Lines per run (10: every 10 %).
    """

    def __init__(self, label: str = "rpo", stream: TextIO | None = None, steps: int = 10) -> None:
        self.label, self.stream, self.steps = label, stream, steps
        self._t0 = self._span = self._wall0 = 0.0
        self._next = 1

    def on_start(self, columns, t0, t_stop):
        self.stream = self.stream or sys.stderr
        self._t0, self._span, self._wall0, self._next = t0, t_stop - t0, time.perf_counter(), 1

    def on_progress(self, t):
        if self._span <= 0:
            return
        done = (t - self._t0) / self._span
        # one line for the highest tenth passed (a coarse progress rate may pass several at once)
        if done + 1e-9 >= self._next / self.steps:
            self._next = int(done * self.steps + 1e-9) + 1
            print(f"{self.label}: {min(done, 1.0):4.0%} ({t - self._t0:.1f}/{self._span:.1f} s simulated, "
                  f"{time.perf_counter() - self._wall0:.1f} s wall)", file=self.stream, flush=True)


def progress_observer(label: str, stream: TextIO | None = None) -> Observer:
    """A tqdm bar when ``stream`` (default stderr) is a terminal, else :class:`ProgressLines`.

    Parameters
    ----------
    label : str
        The run's name.
    stream : file, optional
        The stream the progress goes to; default ``sys.stderr``.

    Returns
    -------
    Observer
    """
    stream = stream or sys.stderr
    is_tty = getattr(stream, "isatty", lambda: False)()
    return ProgressBar(label) if is_tty else ProgressLines(label, stream)
