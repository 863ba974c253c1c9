"""Run plain blocks, in this process and without FMI, through the same master.

:class:`BlockSlave` gives a block object the slave interface the master uses
(variables by FMI scalar name, typed get/set, ``do_step``); :class:`BlockSystem`
holds block instances and connections the way
:class:`~rpo.systems.structure.SystemStructure` holds FMUs; and
:func:`simulate_blocks` runs it with the algorithm, observers, manipulators
and recording of :func:`~rpo.systems.master.run.simulate_system`. A block's
exception propagates unchanged, so ``pdb`` (or a breakpoint in the block)
stops inside the block while the system runs around it.

Blocks are taken duck-typed (this package never imports ``rpo.blocks``): an
object with ``spec`` (``inputs``, ``outputs``: ports with ``name``, ``kind``,
``size``, ``fmi_names``, ``default_value()``), ``initialize(t0, u)`` and
``step(t, dt, u)``, as ``rpo.blocks.ports.Block``. Values cross as the FMU
wrapper hands them over: scalars by FMI type, real vectors as float arrays.
Parameters are the block's own (it is built before it is added); the
wrapper's input checks (finiteness, sizes) are the block's business here.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Iterator

import numpy as np

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import RunResult, execute
from rpo.systems.structure import Connection, vector_elements

_TYPE = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}
_CAST = {"Real": float, "Integer": int, "Boolean": bool,
         "String": lambda v: v.decode() if isinstance(v, bytes) else str(v)}
_STEP_RTOL = 1e-9


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a block, named as its FMU would name it."""

    name: str
    type: str
    causality: str
    valueReference: int  # noqa: N815 - FMPy's attribute name, read by the master


class BlockSlave:
    """A block behind the master's slave interface.

    Parameters
    ----------
    name : str
        Instance name in the system.
    block : object
        The block (duck-typed, see the module docstring).
    inputs : dict, optional
        Start values of inputs, by FMI scalar name (held until connected values arrive).
    """

    def __init__(self, name: str, block: Any, inputs: dict[str, Any] | None = None) -> None:
        self.name, self.block = name, block
        self.variables: dict[str, Variable] = {}
        self._values: list[Any] = []  # by value reference
        self._ports = {"input": tuple(block.spec.inputs), "output": tuple(block.spec.outputs)}
        for causality, ports in self._ports.items():
            for port in ports:
                start = port.default_value()
                elements = np.atleast_1d(start) if port.kind == "real" else [start]
                for fmi_name, value in zip(port.fmi_names, elements):
                    var = Variable(fmi_name, _TYPE[port.kind], causality, len(self._values))
                    self.variables[fmi_name] = var
                    self._values.append(_CAST[var.type](value))
        # per port: name, value references, vector?, cast (resolved once: the per-step path)
        self._in = [(p.name, self._vrs(p), p.size > 1) for p in self._ports["input"]]
        self._out = [(p.name, self._vrs(p), p.size > 1, _CAST[_TYPE[p.kind]]) for p in self._ports["output"]]
        self.t0 = self.t = 0.0
        self.steps = 0
        for fmi_name, value in (inputs or {}).items():
            var = self.variables.get(fmi_name)
            if var is None or var.causality != "input":
                raise SystemStructureError(f"{fmi_name!r} is not an input (set to {value!r})", name)
            self._values[var.valueReference] = _CAST[var.type](value)

    def _vrs(self, port: Any) -> list[int]:
        return [self.variables[n].valueReference for n in port.fmi_names]

    # -- life cycle, as slaves.Slave ------------------------------------------
    def setup(self, start_time: float) -> None:
        self.t0 = self.t = start_time

    def enter_initialization(self) -> None:
        """Nothing to do: the inputs set now are read by ``initialize``."""

    def exit_initialization(self) -> None:
        self._store(self.block.initialize(self.t0, self._inputs()))

    def do_step(self, t: float, h: float) -> None:
        self.t = t
        self._store(self.block.step(t, h, self._inputs()))
        self.steps += 1

    def close(self) -> None:
        """Nothing to free: the block stays the caller's."""

    # -- values ------------------------------------------------------------------
    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def type_of(self, name: str) -> str:
        return self.variables[name].type

    def set_typed(self, kind: str, vrs: list[int], values: list[Any]) -> None:
        cast = _CAST[kind]
        for vr, v in zip(vrs, values):
            self._values[vr] = cast(v)

    def get_typed(self, kind: str, vrs: list[int]) -> list[Any]:
        return [self._values[vr] for vr in vrs]

    def _inputs(self) -> dict[str, Any]:
        vals = self._values
        return {name: np.array([vals[i] for i in vrs], dtype=float) if vector else vals[vrs[0]]
                for name, vrs, vector in self._in}

    def _store(self, y: Any) -> None:
        missing = [name for name, *_ in self._out if name not in y]
        if missing:
            raise SystemStructureError(f"block returned no value for {missing}", f"{self.name} at t={self.t:.6g} s")
        vals = self._values
        for name, vrs, vector, cast in self._out:
            for vr, v in zip(vrs, np.atleast_1d(y[name]) if vector else (y[name],)):
                vals[vr] = cast(v)


@dataclass
class BlockComponent:
    """One block instance in a :class:`BlockSystem`."""

    name: str
    block: Any
    step: float | None = None
    inputs: dict[str, Any] = field(default_factory=dict)


@dataclass
class BlockSystem:
    """Blocks and connections, shaped like a ``SystemStructure`` for the master.

    Parameters
    ----------
    name : str
        System name (labels errors and the progress bar).
    base_step : float
        Base step ``h0`` [s]; every component's step is a multiple of it.
    start_time : float
        ``t0`` [s].
    stop_time : float, optional
        Default stop time [s].
    """

    name: str
    base_step: float
    start_time: float = 0.0
    stop_time: float | None = None
    components: list[BlockComponent] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    initialization_order: list[str] = field(default_factory=list)
    stepping_order: list[str] = field(default_factory=list)  # as SystemStructure.stepping_order

    def add(self, name: str, block: Any, step: float | None = None, **inputs: Any) -> BlockComponent:
        """Add a block instance (built with its parameters), with input start values; return it."""
        comp = BlockComponent(name, block, step, dict(inputs))
        self.components.append(comp)
        return comp

    def connect(self, src: str, dst: str) -> None:
        """Connect ``"a.port"`` to ``"b.port"``; a vector port connects every element."""
        (s, sv), (d, dv) = _split(src), _split(dst)
        names = self._variables(s)
        if sv in names:
            self.connections.append(Connection(s, sv, d, dv))
            return
        elements = vector_elements(names, sv)
        if not elements:
            raise SystemStructureError(f"{src}: no such variable", self.name)
        self.connections.extend(Connection(s, f"{sv}[{i}]", d, f"{dv}[{i}]") for i in range(1, len(elements) + 1))

    def decimation(self, comp: BlockComponent) -> int:
        """Integer ``k`` with ``step = k * base_step``."""
        step = self.base_step if comp.step is None else comp.step
        return int(round(step / self.base_step))

    def validate(self) -> None:
        """Check steps and connections; raise one error listing every problem."""
        problems, fed = [], {}
        names = [c.name for c in self.components]
        for comp in self.components:
            try:
                BlockSlave(comp.name, comp.block, comp.inputs)
            except SystemStructureError as exc:
                problems.extend(exc.problems)
            step = self.base_step if comp.step is None else comp.step
            k = step / self.base_step
            if names.count(comp.name) > 1:
                problems.append(f"component name {comp.name!r} used twice")
            if round(k) < 1 or abs(k - round(k)) > _STEP_RTOL * max(1.0, k):
                problems.append(f"{comp.name}: step {step} s is not a positive integer multiple "
                                f"of the base step {self.base_step} s")
        for con in self.connections:
            src, dst = self._variables(con.src).get(con.src_var), self._variables(con.dst).get(con.dst_var)
            if src is None or src.causality != "output":
                problems.append(f"connection {con}: {con.src}.{con.src_var} is not an output")
            elif dst is None or dst.causality != "input":
                problems.append(f"connection {con}: {con.dst}.{con.dst_var} is not an input")
            elif src.type != dst.type:
                problems.append(f"connection {con}: type {src.type} -> {dst.type}")
            elif (con.dst, con.dst_var) in fed:
                problems.append(f"{con.dst}.{con.dst_var} is fed twice ({fed[con.dst, con.dst_var]} and {con})")
            fed.setdefault((con.dst, con.dst_var), con)
        if problems:
            raise SystemStructureError(problems, self.name)

    def _variables(self, name: str) -> dict[str, Variable]:
        for comp in self.components:
            if comp.name == name:
                return BlockSlave(name, comp.block).variables
        raise SystemStructureError(f"no component named {name!r}", self.name)


@contextmanager
def open_blocks(components: list[BlockComponent]) -> Iterator[dict[str, BlockSlave]]:
    """The slaves of ``components`` (nothing to free on exit)."""
    yield {c.name: BlockSlave(c.name, c.block, c.inputs) for c in components}


def simulate_blocks(system: BlockSystem, options: RunOptions = RunOptions()) -> RunResult:
    """Run a :class:`BlockSystem` in this process, as ``simulate_system`` runs FMUs.

    Parameters
    ----------
    system : BlockSystem
        The blocks and their connections.
    options : RunOptions
        As for :func:`~rpo.systems.master.run.simulate_system`.

    Returns
    -------
    RunResult
        Samples, times, steps and CPU time per block.

    Raises
    ------
    SystemStructureError
        Bad steps or connections (all listed), before anything runs.
    """
    system.validate()
    return execute(system, open_blocks, options)


def _split(dotted: str) -> tuple[str, str]:
    comp, sep, var = dotted.partition(".")
    if not sep or not comp or not var:
        raise SystemStructureError(f"expected 'component.variable', got {dotted!r}")
    return comp, var
