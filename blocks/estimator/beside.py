"""A call run on a second core while the caller goes on: for OpenCV and numba work that releases the GIL."""

from __future__ import annotations

import threading
from typing import Any, Callable

__all__ = ["Beside"]


class Beside:
    """``fn(*args)`` on a thread of its own, started now; :meth:`result` joins it.

    ``cv2.StereoBM.compute`` releases the GIL, so the two searches of a pair
    take about half the wall time on two cores (9.2 -> 4.8 ms measured on the
    nominal crop, OpenCV's default two threads). A thread per call, not a pool:
    nothing outlives the call, so there is nothing to shut down when an FMU is
    freed, and the FMU is still driven from the master's thread only.
    """

    def __init__(self, fn: Callable[..., Any], *args: Any) -> None:
        self._out: list[Any] = []
        self._error: list[BaseException] = []
        name = f"rpo-beside-{getattr(fn, '__name__', 'call')}"
        self._thread = threading.Thread(target=self._run, args=(fn, args), name=name, daemon=True)
        self._thread.start()

    def _run(self, fn: Callable[..., Any], args: tuple) -> None:
        try:
            self._out.append(fn(*args))
        except BaseException as exc:  # handed to the caller's thread by result()
            self._error.append(exc)

    def result(self) -> Any:
        """The return value, once the thread has finished; its exception re-raised here."""
        self._thread.join()
        if self._error:
            raise self._error[0]
        return self._out[0]
