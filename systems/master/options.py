"""How to run a system: one frozen record instead of a long argument list."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence


@dataclass(frozen=True)
class RunOptions:
    """Options of one run of the master.

    Parameters
    ----------
    stop_time : float, optional
        End of the run [s]; default the system's ``stopTime``.
    output_interval : float, optional
        Recording interval [s], a multiple of the base step (default: base step).
    record : sequence of str, optional
        ``"component.variable"`` names (vector base names expand) or fnmatch
        patterns (``"dynamics.r_*"``: ``*`` and ``?``, brackets literal;
        signals only, parameters by exact name); default: every non-String
        output.
    algorithm : {"gauss-seidel", "jacobi"}
        Order of the components within a tick.
    out_dir : path, optional
        Where ``results.csv`` is streamed while the run goes.
    progress : bool
        Show a progress bar.
    observers : sequence of Observer
        Extra observers (they only watch).
    manipulators : sequence of Manipulator
        Fault injection (they only edit what crosses the connections).
    """

    stop_time: float | None = None
    output_interval: float | None = None
    record: Sequence[str] | None = None
    algorithm: str = "gauss-seidel"
    out_dir: str | Path | None = None
    progress: bool = False
    observers: Sequence[Any] = ()
    manipulators: Sequence[Any] = ()
