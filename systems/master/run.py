"""Run a system: the execution of the fixed-step multi-rate master.

The parts, after libcosim: this module is the *execution* (it owns the
slaves, the run's time grid, recording, CPU accounting, the progress rate);
the stepping rules are the *algorithm* (:mod:`~rpo.systems.master.algorithm`);
observers watch through read-only views (:mod:`~rpo.systems.master.observers`);
manipulators edit what crosses the connections
(:mod:`~rpo.systems.master.manipulators`). :func:`execute` runs FMUs
(:func:`simulate_system`) or plain blocks (:mod:`~rpo.systems.master.inprocess`).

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
from its next own tick after that (Jacobi: from the next tick on;
``end-of-step``: from the tick where the producing step ends).
"""

from __future__ import annotations

import contextlib
import fnmatch
import functools
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, ContextManager, Iterable, Sequence

import numpy as np

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.algorithm import ALGORITHMS, FixedStepAlgorithm
from rpo.systems.master.checks import check_manipulators, check_out_dir, run_grid
from rpo.systems.master.connections import TYPES, Transfers
from rpo.systems.master.manipulators import Manipulator
from rpo.systems.master import interrupts
from rpo.systems.master.observers import CsvWriter, FloatRow, MemoryRecorder, Observer, SlaveView
from rpo.systems.master.observers import read_results
from rpo.systems.master.options import RunOptions
from rpo.systems.master.progress import progress_observer
from rpo.systems.master.scheduler import gauss_seidel_order
from rpo.systems.master.slaves import Slave, open_slaves
from rpo.systems.master.units import UnitsSidecar
from rpo.systems.outputs import claim
from rpo.systems.structure import SystemStructure, vector_elements

__all__ = ["ALGORITHMS", "RunResult", "simulate_system", "execute"]

PROGRESS_TICKS = 10  # observers hear on_progress every this many ticks


@dataclass
class RunResult:
    """What a run leaves behind.

    ``samples`` are kept in memory for a run without an output folder. With
    one they go to ``results.csv``; the writer's copy of the rows comes along
    up to :data:`~rpo.systems.master.observers.MIRROR_BYTES`, and a longer run
    (memory stays bounded however long) reads them back from the file on first use.
    """

    csv_path: Path | None
    wall_time: float
    sim_time: float
    steps: dict[str, int]
    cpu_time: dict[str, float] = field(default_factory=dict)
    memory: np.ndarray | None = field(default=None, repr=False)
    csv_stamp: tuple | None = field(default=None, repr=False)

    @property
    def samples(self) -> np.ndarray:
        """Structured array: ``time`` [s] and one float field per recorded variable.

        Raises
        ------
        OutputError
            ``results.csv`` was removed or replaced since the run.
        """
        if self.memory is None:
            self.memory = read_results(self.csv_path, self.csv_stamp)
        return self.memory

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")


def simulate_system(structure: SystemStructure, options: RunOptions = RunOptions()) -> RunResult:
    """Run ``structure`` from its start time to ``options.stop_time``.

    Parameters
    ----------
    structure : SystemStructure
        The system (FMUs, connections, parameters).
    options : RunOptions
        Stop time, recording, algorithm, output folder, observers,
        manipulators (defaults: the system's stop time, every non-String
        output at every base step, Gauss-Seidel).

    Returns
    -------
    RunResult
        Samples, wall and simulated time, steps and CPU time per component.

    Raises
    ------
    SystemStructureError
        The system is inconsistent (checked before anything is loaded).
    FmuStepError
        An FMU failed; the samples up to that time are already on disk.
    OutputError
        The output folder is in use by another run, or writing to it failed
        (full disk, file-size limit); ``results.csv`` keeps its whole rows.
    Terminated
        SIGTERM (a ``KeyboardInterrupt``): the run stopped between ticks,
        its rows so far on disk, every FMU freed.
    """
    structure.validate()
    return execute(structure, open_slaves, options)


def execute(system: Any, open_all: Callable[[list], ContextManager[dict[str, Any]]],
            options: RunOptions = RunOptions()) -> RunResult:
    """Run an already validated system on the slaves that ``open_all`` opens.

    Parameters
    ----------
    system : SystemStructure or alike
        ``name``, ``components`` (each with ``name``), ``connections``,
        ``base_step``, ``start_time``, ``stop_time``, ``initialization_order``
        and ``decimation(component)``.
    open_all : callable
        ``open_all(system.components)``: a context manager giving the slaves
        by name (:func:`~rpo.systems.master.slaves.open_slaves` for FMUs) and
        closing them on exit.
    options : RunOptions
        As for :func:`simulate_system`.
    """
    if options.algorithm not in ALGORITHMS:
        raise SystemStructureError(f"algorithm must be one of {ALGORITHMS}, got {options.algorithm!r}", system.name)
    n_ticks, k_out = run_grid(system, options)  # every outside value refused in one line, before loading
    check_manipulators(system, options.manipulators)
    check_out_dir(options.out_dir)
    csv = CsvWriter(Path(options.out_dir) / "results.csv") if options.out_dir is not None else None
    memory = MemoryRecorder() if csv is None else None  # with a folder the writer keeps them (bounded)
    watchers = [w for w in (memory, *options.observers, csv) if w is not None] \
        + ([progress_observer(system.name)] if options.progress else [])  # a bar on a terminal only
    folder = claim(options.out_dir) if csv is not None else contextlib.nullcontext()
    wall0 = time.perf_counter()
    # the folder is claimed before any FMU loads; SIGTERM is held off FMU code (interrupts.py)
    with folder, interrupts.orderly_stop(), interrupts.deferred(), open_all(system.components) as slaves:
        # the units sidecar needs the slaves' model descriptions: made once they are open
        units = [UnitsSidecar(csv.path.with_name("results.units.json"), slaves)] if csv is not None else []
        cpu = _loop(system, slaves, watchers + units, options, n_ticks, k_out)
        steps = {name: s.steps for name, s in slaves.items()}
    interrupts.check()  # a SIGTERM during the clean-up
    return RunResult(csv.path if csv else None, time.perf_counter() - wall0, n_ticks * system.base_step, steps,
                     cpu, memory.result() if memory else csv.mirrored(), csv.stamp if csv else None)


def _loop(system: Any, slaves: dict[str, Any], watchers: list[Observer], options: RunOptions,
          n_ticks: int, k_out: int) -> dict[str, float]:
    """Initialise and step the slaves, recording; every observer is finished however it ends."""
    h0, t0 = system.base_step, system.start_time
    decimation = {c.name: system.decimation(c) for c in system.components}
    transfers = Transfers(slaves, system.connections)
    order = list(getattr(system, "stepping_order", None) or
                 gauss_seidel_order([c.name for c in system.components], transfers.sources_of()))
    algorithm = FixedStepAlgorithm(order, decimation, t0, h0, n_ticks, options.algorithm)
    recorder = _Recording(slaves, options.record)
    hooks = _Hooks(slaves, watchers, options.manipulators)
    cpu = {name: 0.0 for name in slaves}
    ok, message = False, ""
    try:
        for w in watchers:
            w.on_start(recorder.columns, t0, t0 + n_ticks * h0)
        _initialize(slaves, system.initialization_order or order, transfers, t0)
        for n in range(n_ticks):
            interrupts.check()  # between ticks: the rows so far are whole, no FMU code is running
            t = algorithm.time(n)
            if n % k_out == 0:
                _sample(watchers, t, recorder.read())
            algorithm.tick(n, slaves, transfers, hooks, cpu)
            if n % PROGRESS_TICKS == 0:
                for w in watchers:
                    w.on_progress(t)
        interrupts.check()
        _sample(watchers, t0 + n_ticks * h0, recorder.read())
        for w in watchers:
            w.on_progress(t0 + n_ticks * h0)
        ok = True
    except Exception as exc:
        message = str(exc)
        raise
    finally:
        _finish(watchers, ok, message)
    return cpu


def _finish(watchers: list[Observer], ok: bool, message: str) -> None:
    """``on_finish`` of every observer, even after one raised (the first error is raised at the end)."""
    error: BaseException | None = None
    for w in watchers:
        try:
            w.on_finish(ok, message)
        except BaseException as exc:  # noqa: BLE001 - re-raised below, once every observer is finished
            error = error or exc
    if error is not None:
        raise error


class _Hooks:
    """Observers (through read-only views) and manipulators, as the algorithm calls them."""

    def __init__(self, slaves: dict[str, Any], watchers: Sequence[Observer],
                 manipulators: Iterable[Manipulator]) -> None:
        # only observers that override on_step are called (it runs after every step)
        self.step_watchers = [w for w in watchers if type(w).on_step is not Observer.on_step]
        self.views = {name: SlaveView(s) for name, s in slaves.items()} if self.step_watchers else {}
        self.manipulators = list(manipulators)

    def observe(self, name: str, t_end: float) -> None:
        for w in self.step_watchers:
            w.on_step(name, t_end, self.views[name])

    def keep(self, name: str, t_start: float, t_end: float) -> bool:
        return not self.manipulators or all(m.keep_publish(name, t_start, t_end) for m in self.manipulators)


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
    """Which variables are recorded, resolved to value references once.

    A slave whose ``changes`` count (steps, sets) is the same as at the last
    row has the same outputs: its values are reused, not read again (the 5 s
    camera and estimator are read once per image, not every 0.1 s row).
    """

    def __init__(self, slaves: dict[str, Slave], record: Sequence[str] | None) -> None:
        self.slaves = slaves
        names = _expand(slaves, record)
        self.columns = names
        # per slave and type: its bound reader and the column index of each value
        self.plan: list[tuple[Slave, Callable[[], list[Any]], list[int], slice | None, bool]] = []
        for slave in slaves.values():
            for kind in TYPES:
                cols = [i for i, n in enumerate(names) if n.split(".", 1)[0] == slave.name
                        and slave.type_of(n.split(".", 1)[1]) == kind]
                if cols:
                    vrs = [slave.vr(names[i].split(".", 1)[1]) for i in cols]
                    # Real columns of one slave are usually side by side: one slice assignment
                    span = slice(cols[0], cols[-1] + 1) if kind == "Real" and cols == list(
                        range(cols[0], cols[-1] + 1)) else None
                    read = slave.reader(kind, vrs) if hasattr(slave, "reader") else \
                        functools.partial(slave.get_typed, kind, vrs)
                    # an FMU's Real reader gives Python floats (ctypes doubles): no check per row
                    floats = span is not None and getattr(read, "floats", False)
                    self.plan.append((slave, read, cols, span, floats))
        self._row: list[float] = [0.0] * len(names)
        self._seen: list[Any] = [None] * len(self.plan)  # each plan entry's slave.changes at its last read

    def read(self) -> list[float]:
        """The recorded values now, every one a float (a fresh list)."""
        row, seen = self._row, self._seen
        for j, (slave, read, cols, span, floats) in enumerate(self.plan):
            changes = getattr(slave, "changes", None)
            if changes is not None and changes == seen[j]:
                continue
            seen[j] = changes
            values = read()
            if span is not None and (floats or set(map(type, values)) == {float}):
                row[span] = values
                continue
            for i, v in zip(cols, values):
                row[i] = float(v)  # Integer and Boolean (0/1) columns too: one number type per row
        return FloatRow(row)


def _expand(slaves: dict[str, Slave], record: Sequence[str] | None) -> list[str]:
    if record is None:
        return [f"{s.name}.{v.name}" for s in slaves.values() for v in s.variables.values()
                if v.causality == "output" and v.type != "String"]
    out, problems = [], []
    for item in record:
        comp, _, var = item.partition(".")
        if any(c in item for c in "*?"):  # an fnmatch pattern (--output-variables 'dynamics.r_*')
            matches = _matching(slaves, item)
            out.extend(n for n in matches if n not in out)
            if not matches:
                problems.append(f"record {item!r}: the pattern matches no non-String variable")
            continue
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


def _matching(slaves: dict[str, Slave], pattern: str) -> list[str]:
    """Non-String, non-parameter ``comp.var`` names matching an fnmatch pattern (``*``, ``?``).

    Parameters (constant over a run) are recorded only when named exactly:
    ``dynamics.*`` means the dynamics' signals, not its forty settings.
    """
    # "[" is literal: element names such as r_TC_H[2] are matched as written ("dynamics.r_TC_H[*]")
    regex = fnmatch.translate(pattern.replace("[", "[[]"))
    found = [f"{s.name}.{v.name}" for s in slaves.values() for v in s.variables.values()
             if v.type != "String" and v.causality not in ("parameter", "calculatedParameter")]
    return [n for n in found if re.fullmatch(regex, n)]
