"""Run a system: the fixed-step multi-rate master loop.

Semantics (see :mod:`rpo.systems.master.scheduler` for the ordering rules):

1. Every FMU is instantiated, its parameters and input start values set,
   ``setupExperiment(t0)`` called.
2. Initialisation, in the system's initialisation order (default: the
   Gauss-Seidel order): each FMU enters initialisation mode, receives the
   outputs of the FMUs already initialised, leaves it; its outputs are read
   and published.
3. Tick ``n = 0 .. N-1`` (``t = t0 + n*h0``): the values at ``t`` are
   recorded when ``t`` is on the output grid; then each due component, in
   order, gets its inputs (only from sources that published since) and does
   ``doStep(t, k*h0)``; its outputs are published (Gauss-Seidel: at once;
   Jacobi: at the end of the tick). The last step of a slow component is
   clipped to the stop time.
4. The values at the stop time are recorded, every FMU terminated and freed.

A value produced by a step ``[t, t+h]`` is therefore visible to a component
later in the Gauss-Seidel order at the same tick ``t``, and to any component
from its next own tick after that (Jacobi: from the next tick on).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.connections import TYPES, Transfers
from rpo.systems.master.observers import CsvWriter, MemoryRecorder, Observer, ProgressBar
from rpo.systems.master.scheduler import gauss_seidel_order, tick_count
from rpo.systems.master.slaves import Slave, open_slaves
from rpo.systems.structure import SystemStructure, vector_elements

ALGORITHMS = ("gauss-seidel", "jacobi")


class Manipulator:
    """Edits what crosses the connections (fault injection); base keeps everything."""

    def keep_publish(self, component: str, t_start: float, t_end: float) -> bool:
        """False drops the outputs ``component`` produced by its step ``[t_start, t_end]``."""
        return True


@dataclass
class RunResult:
    """What a run leaves behind."""

    samples: np.ndarray
    csv_path: Path | None
    wall_time: float
    sim_time: float
    steps: dict[str, int]
    cpu_time: dict[str, float] = field(default_factory=dict)

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")


def simulate_system(structure: SystemStructure, stop_time: float | None = None, *,
                    output_interval: float | None = None, record: Sequence[str] | None = None,
                    algorithm: str = "gauss-seidel", out_dir: str | Path | None = None,
                    progress: bool = False, observers: Iterable[Observer] = (),
                    manipulators: Iterable[Manipulator] = ()) -> RunResult:
    """Run ``structure`` from its start time to ``stop_time``.

    Parameters
    ----------
    stop_time : float, optional
        End of the run [s]; default the system's ``stopTime``.
    output_interval : float, optional
        Recording interval [s], a multiple of the base step (default: base step).
    record : sequence of str, optional
        ``"component.variable"`` names (vector base names expand); default:
        every non-String output.
    algorithm : {"gauss-seidel", "jacobi"}
    out_dir : path, optional
        Where ``results.csv`` is streamed while the run goes.
    progress : bool
        Show a progress bar on the terminal.

    Raises
    ------
    SystemStructureError
        The system is inconsistent (checked before anything is loaded).
    FmuStepError
        An FMU failed; the samples up to that time are already on disk.
    """
    structure.validate()
    stop = structure.stop_time if stop_time is None else stop_time
    if stop is None:
        raise SystemStructureError("no stop time given and none in the system file", structure.name)
    if algorithm not in ALGORITHMS:
        raise SystemStructureError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}", structure.name)
    h0, t0 = structure.base_step, structure.start_time
    n_ticks = _grid(t0, stop, h0, structure.name)
    k_out = _grid(0.0, output_interval, h0, "output interval") if output_interval else 1
    decimation = {c.name: structure.decimation(c) for c in structure.components}

    memory = MemoryRecorder()
    csv_path = Path(out_dir) / "results.csv" if out_dir is not None else None
    watchers = [memory, *observers] + ([CsvWriter(csv_path)] if csv_path else []) + ([ProgressBar(structure.name)] if progress else [])
    manipulators = list(manipulators)
    step_watchers = [w for w in watchers if type(w).on_step is not Observer.on_step]
    wall0 = time.perf_counter()
    with open_slaves(structure.components) as slaves:
        transfers = Transfers(slaves, structure.connections)
        order = gauss_seidel_order([c.name for c in structure.components], transfers.sources_of())
        recorder = _Recording(slaves, record)
        cpu = {name: 0.0 for name in slaves}
        schedule = [(name, decimation[name]) for name in order]
        fed = {name for name in slaves if transfers.routes.get(name)}
        for w in watchers:
            w.on_start(recorder.columns, t0, t0 + n_ticks * h0)
        ok, message = False, ""
        try:
            _initialize(slaves, structure.initialization_order or order, transfers, t0)
            for n in range(n_ticks):
                t = t0 + n * h0
                if n % k_out == 0:
                    _sample(watchers, t, recorder.read())
                pending = []
                for name, k in schedule:
                    if n % k:
                        continue
                    c0 = time.perf_counter()
                    h = min(k, n_ticks - n) * h0
                    if name in fed:
                        transfers.feed(name)
                    slaves[name].do_step(t, h)
                    values = transfers.read_outputs(name)
                    for w in step_watchers:
                        w.on_step(name, t + h, slaves[name])
                    if not manipulators or all(m.keep_publish(name, t, t + h) for m in manipulators):
                        if algorithm == "jacobi":
                            pending.append((name, values))
                        else:
                            transfers.publish(name, values)
                    cpu[name] += time.perf_counter() - c0
                for name, values in pending:
                    transfers.publish(name, values)
                if n % 10 == 0:
                    for w in watchers:
                        w.on_progress(t)
            _sample(watchers, t0 + n_ticks * h0, recorder.read())
            for w in watchers:
                w.on_progress(t0 + n_ticks * h0)
            ok = True
        except Exception as exc:
            message = str(exc)
            raise
        finally:
            for w in watchers:
                w.on_finish(ok, message)
        steps = {name: s.steps for name, s in slaves.items()}
    return RunResult(memory.result(), csv_path, time.perf_counter() - wall0, n_ticks * h0, steps, cpu)


def _grid(start: float, stop: float, step: float, what: str) -> int:
    try:
        return tick_count(start, stop, step)
    except ValueError as exc:
        raise SystemStructureError(str(exc), what) from None


def _initialize(slaves: dict[str, Slave], order: list[str], transfers: Transfers, t0: float) -> None:
    for name in order:
        slaves[name].setup(t0)
    for name in order:
        slaves[name].enter_initialization()
        transfers.feed(name)
        slaves[name].exit_initialization()
        transfers.publish(name, transfers.read_outputs(name))


def _sample(watchers: list[Observer], t: float, row: list[Any]) -> None:
    for w in watchers:
        w.on_sample(t, row)


class _Recording:
    """Which variables are recorded, resolved to value references once."""

    def __init__(self, slaves: dict[str, Slave], record: Sequence[str] | None) -> None:
        self.slaves = slaves
        names = _expand(slaves, record)
        self.columns = names
        # per slave and type: vrs and the column index of each
        self.plan: list[tuple[Slave, str, list[int], list[int]]] = []
        for slave in slaves.values():
            for kind in TYPES:
                cols = [i for i, n in enumerate(names) if n.split(".", 1)[0] == slave.name
                        and slave.type_of(n.split(".", 1)[1]) == kind]
                if cols:
                    vrs = [slave.vr(names[i].split(".", 1)[1]) for i in cols]
                    self.plan.append((slave, kind, vrs, cols))

    def read(self) -> list[Any]:
        row: list[Any] = [0.0] * len(self.columns)
        for slave, kind, vrs, cols in self.plan:
            for i, v in zip(cols, slave.get_typed(kind, vrs)):
                row[i] = v
        return row


def _expand(slaves: dict[str, Slave], record: Sequence[str] | None) -> list[str]:
    if record is None:
        return [f"{s.name}.{v.name}" for s in slaves.values() for v in s.variables.values()
                if v.causality == "output" and v.type != "String"]
    out, problems = [], []
    for item in record:
        comp, _, var = item.partition(".")
        if comp not in slaves:
            problems.append(f"record {item!r}: no component {comp!r}")
            continue
        names = slaves[comp].variables
        if var in names and names[var].type != "String":
            out.append(item)
        elif vector_elements(names, var):
            out.extend(f"{comp}.{e}" for e in vector_elements(names, var))
        else:
            problems.append(f"record {item!r}: no such non-String variable")
    if problems:
        raise SystemStructureError(problems, "record")
    return out
