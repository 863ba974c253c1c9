"""Checks of one run's options against its system, before any FMU is loaded.

Every value here comes from outside (``rpo run --stop-time``, ``rpo.run(...)``)
and is refused with one line naming it and its value: a stop time that is
not a finite time after the start, an output interval that is not a finite
multiple of at least one base step, a fault for a component the system does
not have, an output folder that is a file or cannot be written.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import Any

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.options import RunOptions
from rpo.systems.master.scheduler import tick_count
from rpo.systems.outputs import unusable_folder

__all__ = ["run_grid", "check_manipulators", "check_out_dir"]


def run_grid(system: Any, options: RunOptions) -> tuple[int, int]:
    """Ticks of the run and base steps per output interval.

    Parameters
    ----------
    system : SystemStructure or alike
        ``name``, ``base_step`` [s], ``start_time`` [s], ``stop_time`` [s] or None.
    options : RunOptions
        ``stop_time`` [s] (None: the system's) and ``output_interval`` [s].

    Returns
    -------
    n_ticks, k_out : int
        Base ticks from start to stop; output every ``k_out`` ticks.

    Raises
    ------
    SystemStructureError
        No stop time; a stop time not a finite time after the start or off the
        base-step grid; an output interval not finite, <= 0, below one base
        step or not a multiple of it.
    """
    stop = system.stop_time if options.stop_time is None else options.stop_time
    if stop is None:
        raise SystemStructureError("no stop time given and none in the system file", system.name)
    h0, t0 = system.base_step, system.start_time
    if not _finite(stop) or stop <= t0:
        raise SystemStructureError(f"stop time must be a finite time after the start time {t0} s, got {stop!r}",
                                   system.name)
    n_ticks = _ticks(t0, stop, h0, "stop time", system.name)
    interval = options.output_interval
    if interval is None:
        return n_ticks, 1
    if not _finite(interval) or interval <= 0:
        raise SystemStructureError(f"output interval must be a finite time > 0 s, got {interval!r}", system.name)
    if interval < h0 * (1 - 1e-9):
        raise SystemStructureError(f"output interval {interval} s is shorter than the base step {h0} s", system.name)
    return n_ticks, _ticks(0.0, interval, h0, "output interval", system.name)


def check_manipulators(system: Any, manipulators: Any) -> None:
    """Refuse faults aimed at a component the system does not have.

    Raises
    ------
    SystemStructureError
        Lists every such fault and the components there are.
    """
    names = [c.name for c in system.components]
    unknown = [f"{type(m).__name__} for {m.component!r}" for m in manipulators
               if isinstance(getattr(m, "component", None), str) and m.component not in names]
    if unknown:
        raise SystemStructureError(f"fault injection for a component not in the system: {', '.join(unknown)} "
                                   f"(components: {', '.join(names)})", system.name)


def check_out_dir(out_dir: str | Path | None) -> None:
    """Create the output folder, or refuse it with one line.

    Raises
    ------
    SystemStructureError
        The path is a file, cannot be created or is not writable.
    """
    if out_dir is None:
        return
    problem = unusable_folder(Path(out_dir))
    if problem:
        raise SystemStructureError(problem, "out")


def _finite(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _ticks(start: float, stop: float, step: float, what: str, source: str) -> int:
    try:
        return tick_count(start, stop, step)
    except ValueError as exc:
        raise SystemStructureError(f"{what}: {exc}", source) from None
