"""A co-simulation system as pure data: components, connections, parameters.

``SystemStructure`` is what an ``.ssd`` file holds (``rpo.systems.ssp``) and what
the master runs (``rpo.systems.master.run``). It is validated as a whole
(:meth:`SystemStructure.validate`) against the FMUs' model descriptions: every
problem found is listed in one :class:`~rpo.systems.errors.SystemStructureError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from rpo.systems import values
from rpo.systems.errors import FmuFileError, SystemStructureError
from rpo.systems.fmu_check import check_fmu

_STEP_RTOL = 1e-9  # a step is a multiple of the base step if k*h0 matches to this relative error


@dataclass
class Component:
    """One FMU instance in a system.

    Parameters
    ----------
    name : str
        Instance name, unique in the system (``dynamics``, ``camera`` ...).
    fmu : Path
        The ``.fmu`` file.
    step : float, optional
        Communication step of this instance [s]; ``None`` means the base step.
    params : dict
        Start values of parameters (and inputs), by FMI variable name.
    notes : dict
        Why a value was chosen, by variable name: written as an XML comment
        beside the parameter in the ``.ssd`` (the scenario's documentation).
    """

    name: str
    fmu: Path
    step: float | None = None
    params: dict[str, Any] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """``src.var -> dst.var`` between two scalar FMI variables."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass
class SystemStructure:
    """Components and connections, with the base step and default experiment."""

    name: str
    base_step: float
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float | None = None
    # Order in which FMUs leave initialisation mode; empty: the Gauss-Seidel
    # stepping order. A loop needs it when the component that starts the
    # stepping (a sensor sampling the plant) must see the plant's initial state.
    initialization_order: list[str] = field(default_factory=list)
    # Gauss-Seidel stepping order; empty: the topological order of the connections
    # (master/scheduler.py). An open chain plant -> sensor needs it when the sensor
    # samples at the start of its step: stepped after the plant it would read the
    # plant's state at t + h and label it t.
    stepping_order: list[str] = field(default_factory=list)

    # -- building -----------------------------------------------------------
    def add(self, name: str, fmu: str | Path, step: float | None = None, **params: Any) -> Component:
        """Add a component and return it."""
        comp = Component(name, Path(fmu), step, dict(params))
        self.components.append(comp)
        return comp

    def component(self, name: str) -> Component:
        """The component called ``name``."""
        for comp in self.components:
            if comp.name == name:
                return comp
        raise SystemStructureError(f"no component named {name!r}", self.name)

    def connect(self, src: str, dst: str) -> None:
        """Connect ``"a.var"`` to ``"b.var"``.

        A vector port name (``"dyn.r_CT_C"``) connects every element
        (``r_CT_C[1]``...) found in the source FMU's model description.
        """
        (s, sv), (d, dv) = _split(src), _split(dst)
        names = variables(self.component(s).fmu)
        if sv in names:
            self.connections.append(Connection(s, sv, d, dv))
            return
        elements = vector_elements(names, sv)
        if not elements:
            raise SystemStructureError(f"{src}: no such variable in {self.component(s).fmu.name}", self.name)
        for i in range(1, len(elements) + 1):
            self.connections.append(Connection(s, f"{sv}[{i}]", d, f"{dv}[{i}]"))

    def set(self, target: str, value: Any) -> None:
        """Set a parameter (or input start value) ``"comp.var"``."""
        comp, var = _split(target)
        self.component(comp).params[var] = value

    def set_vector(self, target: str, items: Any) -> None:
        """Set every element of a vector ``"comp.var"`` (``var[1]``...) at once.

        Raises
        ------
        SystemStructureError
            Not a vector of the component's FMU, or ``items`` has another length.
        """
        comp, var = _split(target)
        elements = self._elements(comp, var)
        items = list(items)
        if len(items) != len(elements):
            raise SystemStructureError(f"{target} has {len(elements)} elements, got {len(items)} values {items!r}",
                                       self.name)
        self.component(comp).params.update(zip(elements, items))

    def set_text(self, target: str, raw: str) -> None:
        """Set ``"comp.var"`` from text, parsed by the variable's declared FMI type.

        A vector takes a comma list with one value per element
        (``dynamics.r_TC_H0`` = ``"0,18,0"``); a String takes the text as it is.

        Raises
        ------
        SystemStructureError
            Unknown variable, a value that is not of its type, or a wrong count.
        """
        comp, var = _split(target)
        names = variables(self.component(comp).fmu)
        try:
            if var in names:
                kind = names[var].type
                if kind != "String" and "," in raw:
                    raise ValueError(f"a scalar takes one value, got {raw!r}")
                self.component(comp).params[var] = values.parse(kind, raw)
                return
            elements, parts = vector_elements(names, var), raw.split(",")
            if not elements:
                raise SystemStructureError(f"{comp}: unknown variable {var!r} (set to {raw!r})", self.name)
            if len(parts) != len(elements):
                raise ValueError(f"{len(elements)} elements, got {len(parts)} values in {raw!r}")
            parsed = [values.parse(names[e].type, p) for e, p in zip(elements, parts)]
        except SystemStructureError:
            raise
        except ValueError as exc:
            raise SystemStructureError(f"{target}: {exc}", self.name) from None
        self.component(comp).params.update(zip(elements, parsed))

    def _elements(self, comp: str, var: str) -> list[str]:
        fmu = self.component(comp).fmu
        elements = vector_elements(variables(fmu), var)
        if not elements:
            raise SystemStructureError(f"{comp}: unknown vector variable {var!r} in {fmu.name}", self.name)
        return elements

    # -- derived ------------------------------------------------------------
    def step_of(self, comp: Component) -> float:
        return self.base_step if comp.step is None else comp.step

    def decimation(self, comp: Component) -> int:
        """Integer ``k`` with ``step = k * base_step``."""
        return int(round(self.step_of(comp) / self.base_step))

    # -- validation -----------------------------------------------------------
    def validate(self) -> None:
        """Check the whole system; raise one error listing every problem."""
        problems: list[str] = []
        if not (math.isfinite(self.base_step) and self.base_step > 0):
            problems.append(f"base step must be a finite number > 0 s, got {self.base_step}")
        if not math.isfinite(self.start_time):
            problems.append(f"start time must be a finite number of seconds, got {self.start_time}")
        elif self.stop_time is not None and not (math.isfinite(self.stop_time) and self.stop_time > self.start_time):
            problems.append(f"stop time must be a finite number of seconds after the start time "
                            f"{self.start_time} s, got {self.stop_time}")
        seen: set[str] = set()
        for comp in self.components:
            if comp.name in seen:
                problems.append(f"component name {comp.name!r} used twice")
            seen.add(comp.name)
            problems.extend(self._component_problems(comp))
        if self.initialization_order and sorted(self.initialization_order) != sorted(seen):
            problems.append(f"initialization order {self.initialization_order} must name every component once")
        if self.stepping_order and sorted(self.stepping_order) != sorted(seen):
            problems.append(f"stepping order {self.stepping_order} must name every component once")
        if not problems:
            problems.extend(self._connection_problems())
        if problems:
            raise SystemStructureError(problems, self.name)

    def _component_problems(self, comp: Component) -> list[str]:
        if not comp.fmu.exists():
            return [f"{comp.name}: FMU file not found: {comp.fmu}"]
        try:
            names = variables(comp.fmu)
        except FmuFileError as exc:
            return [f"{comp.name}: {exc}"]
        out = []
        step = self.step_of(comp)
        k = step / self.base_step if self.base_step > 0 else 0
        if not math.isfinite(step) or step <= 0 or abs(k - round(k)) > _STEP_RTOL * max(1.0, k) or round(k) < 1:
            out.append(f"{comp.name}: step {step} s is not a positive integer multiple of the base step {self.base_step} s")
        for var, value in comp.params.items():
            if var not in names:
                out.append(f"{comp.name}: unknown variable {var!r} (set to {value!r})")
            elif names[var].causality not in ("parameter", "input"):
                out.append(f"{comp.name}.{var} is an {names[var].causality}, it cannot be set")
            elif (why := values.problem(names[var].type, value)) is not None:
                out.append(f"{comp.name}.{var} ({names[var].type}): {why}")
        return out

    def _connection_problems(self) -> list[str]:
        out, fed = [], {}
        comps = {c.name: c for c in self.components}
        for con in self.connections:
            if con.src not in comps or con.dst not in comps:
                missing = con.src if con.src not in comps else con.dst
                out.append(f"connection {con}: no component named {missing!r}")
                continue
            src = variables(comps[con.src].fmu).get(con.src_var)
            dst = variables(comps[con.dst].fmu).get(con.dst_var)
            if src is None:
                out.append(f"connection {con}: unknown variable {con.src}.{con.src_var}")
            if dst is None:
                out.append(f"connection {con}: unknown variable {con.dst}.{con.dst_var}")
            if src is None or dst is None:
                continue
            if src.causality != "output":
                out.append(f"connection {con}: source is an {src.causality}, not an output")
            if dst.causality != "input":
                out.append(f"connection {con}: destination is an {dst.causality}, not an input")
            if src.type != dst.type:
                out.append(f"connection {con}: type {src.type} -> {dst.type}")
            key = (con.dst, con.dst_var)
            if key in fed:
                out.append(f"{con.dst}.{con.dst_var} is fed twice ({fed[key]} and {con})")
            fed[key] = con
        return out


def _split(dotted: str) -> tuple[str, str]:
    comp, sep, var = dotted.partition(".")
    if not sep or not comp or not var:
        raise SystemStructureError(f"expected 'component.variable', got {dotted!r}")
    return comp, var


@lru_cache(maxsize=64)
def _variables_cached(path: str, mtime: float) -> dict:
    md = check_fmu(path)  # one line naming the file for anything that is not a whole FMU
    return {v.name: v for v in md.modelVariables}


def variables(fmu: Path) -> dict:
    """FMI scalar variables of an FMU by name (cached per file and mtime)."""
    fmu = Path(fmu)
    if not fmu.is_file():
        check_fmu(fmu)  # raises the one-line FmuFileError (not found, a folder)
    return _variables_cached(str(fmu.resolve()), fmu.stat().st_mtime)


def vector_elements(names: dict, base: str) -> list[str]:
    """``base[1]``, ``base[2]``... present in ``names`` (stops at the first gap)."""
    out, i = [], 1
    while f"{base}[{i}]" in names:
        out.append(f"{base}[{i}]")
        i += 1
    return out
