"""SIGTERM as an orderly stop, like Ctrl-C: results kept, FMUs freed, temporary folders removed.

Ctrl-C (SIGINT) gets the same deferral: Python's own handler raises
``KeyboardInterrupt`` wherever the main thread is, also inside a pythonfmu
FMU's ``doStep``, which then reports "fmi2DoStep returned fatal" and blames
the FMU for the user's Ctrl-C (seen in CI about once in ten runs). A SIGINT
that Python ignores (a job started in the background) stays ignored.

Python's default for SIGTERM is to die at once: no ``finally`` runs, so the
extracted FMU folders and the ``.ssp`` extraction stay in TMPDIR and the last
CSV line may be cut. :func:`orderly_stop` installs a handler (main thread
only: Python delivers signals there) that raises :class:`Terminated`, a
``KeyboardInterrupt``, so every clean-up that Ctrl-C runs also runs for
SIGTERM.

While the master runs FMU code the exception must not be raised inside it:
a pythonfmu FMU runs its Python code in this interpreter and would turn the
exception into an FMI error status, blaming the FMU. Inside
:func:`deferred` the handler only records the request; the master calls
:func:`check` between ticks, where raising is safe. A second SIGTERM while
the first waits raises at once (an FMU that never returns must not make the
process unstoppable).

SIGXFSZ (a file-size limit reached) is ignored as CPython does at start-up,
so that the write fails with ``EFBIG`` and the CSV writer can cut the file
back to whole lines, instead of the process being killed mid-line.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

__all__ = ["Terminated", "orderly_stop", "deferred", "check"]


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM; raised where the run can stop cleanly."""

    def __init__(self) -> None:
        super().__init__("terminated by SIGTERM")


_state = {"requested": False, "raised": False, "deferring": 0}


def _stop(signum: int) -> KeyboardInterrupt:
    """The exception a stop request raises: Terminated for SIGTERM, KeyboardInterrupt for Ctrl-C."""
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _on_stop(signum, frame) -> None:
    """The handler of SIGTERM and Ctrl-C: record the request inside FMU code, else raise it."""
    if _state["raised"]:
        return  # already stopping: a second SIGTERM must not cut the clean-up short
    # deferred: only recorded, unless this is the second request (an FMU that never returns)
    if not _state["deferring"] or _state["requested"]:
        _state["raised"] = True
        raise _stop(signum)
    _state["requested"] = signum


@contextmanager
def orderly_stop() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` while the block runs.

    Does nothing outside the main thread or when already installed (a run
    inside the command line); the previous handlers are restored on exit.
    """
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGTERM) is _on_stop:
        yield
        return
    previous = signal.signal(signal.SIGTERM, _on_stop)
    previous_xfsz = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    # Ctrl-C deferred the same way, unless Python ignores it (started in the background)
    previous_int = signal.signal(signal.SIGINT, _on_stop) \
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler else None
    _state.update(requested=False, raised=False)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL if previous_xfsz is None else previous_xfsz)
        if previous_int is not None:
            signal.signal(signal.SIGINT, previous_int)


@contextmanager
def deferred() -> Iterator[None]:
    """Inside the block SIGTERM is only recorded; :func:`check` raises it."""
    _state["deferring"] += 1
    try:
        yield
    finally:
        _state["deferring"] -= 1


def check() -> None:
    """Raise :class:`Terminated` if SIGTERM arrived while deferred.

    Raises
    ------
    Terminated
        Once per SIGTERM (``KeyboardInterrupt`` for a deferred Ctrl-C).
    """
    if _state["requested"] and not _state["raised"]:
        _state["raised"] = True
        raise _stop(_state["requested"])
