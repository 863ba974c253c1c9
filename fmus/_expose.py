"""Map a block's :class:`~rpo.blocks.ports.BlockSpec` onto pythonfmu variables.

Every rpo FMU is a subclass of :class:`BlockFmu` that only names its block
class. This module does the rest once, for all of them:

* each port element becomes one FMI scalar (vectors as ``name[1..n]`` with a
  getter/setter bound to the element, since pythonfmu's default accessor
  cannot address ``r_CT_C[1]``);
* the unit is written at the head of the description (``"[m] ..."``) and,
  as pythonfmu has no unit attribute, added to the model description with
  its ``UnitDefinitions`` when the FMU is built (:mod:`rpo.fmus._describe`);
* outputs are computed at initialisation: their start values (for tools
  that show them) are what the block outputs after initialising with
  default parameters, marked ``initial="approx"``; images have no start
  (``initial="calculated"``);
* every variable gets an explicit variability (FMPy rejects pythonfmu's
  default for Integer/String/Boolean);
* parameters are ``fixed``: the block is built from them in initialisation
  mode, so a bad parameter fails there with a message naming it;
* in initialisation mode the outputs follow the parameters and inputs (FMI
  2.0: a master may exchange values there, as libcosim does): an output read
  then is computed by ``initialize()`` from the values set so far, again
  whenever they change, and once more on leaving the mode if they changed
  after the last read. A master that reads nothing before leaving it (the
  rpo master) gets one ``initialize()``.

Bad input during a step (NaN, an unreadable image...) raises an
:class:`~rpo.blocks.errors.RpoError` inside the block; it is logged through the
FMI logger and reported as ``fmi2Discard`` so the master stops cleanly and
quotes the message.
"""

from __future__ import annotations

import ctypes
import math
import operator
import sys
from typing import Any, ClassVar

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from rpo.blocks.errors import PortError, RpoError
from rpo.blocks.ports import Block, Port, coerce
from rpo.fmus._describe import complete, initial_outputs
from rpo.fmus._exit import release_state_at_exit
from rpo.fmus._guard import GuardedSlave

_VARIABLE = {"real": Real, "integer": Integer, "boolean": Boolean, "string": String}
_UNPLANNED = object()  # no plan yet for this list of value references
_MAX_PLANS = 256


class BlockFmu(GuardedSlave):
    """Base class: an FMI 2.0 co-simulation slave around one block.

    Its FMI entry points never raise (:mod:`rpo.fmus._guard`: an exception
    reaching pythonfmu's C wrapper corrupts the heap).
    """

    block_class: ClassVar[type[Block]]
    author = "rpo-cosim"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # pythonfmu 0.7 re-executes the FMU script at every fmi2Instantiate and then
        # releases one reference to the script module's globals that it never took
        # (Py_DECREF on the borrowed PyModule_GetDict result in findClass). A script
        # that defines no function of its own loses its globals at the second
        # instantiation in one process and the next call segfaults. Defining the
        # class runs this once per execution: take the reference it will release.
        module = sys.modules.get(cls.__module__)
        if module is not None:
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        release_state_at_exit(type(self).__name__, self.resources)  # see rpo.fmus._exit
        spec = self.block_class.spec
        self.description = spec.doc
        self._values: dict[str, Any] = {}  # parameters and inputs, by FMI scalar name
        # outputs stay in the block's own form and are converted only when a
        # master reads them: a step then costs no per-element Python work
        self._out: dict[str, Any] = {p.name: p.default_value() for p in spec.outputs}
        self._t0 = 0.0
        self._out_vrs: list[int] = []  # value references of the real outputs, in _flatten's order
        self._flat: list[float] | None = None  # the real outputs in _out_vrs order, since the step
        self._in_names: dict[int, str] = {}  # real inputs and parameters: value reference -> FMI name
        # per list of value references a master reads or writes (the same few every step):
        # how to answer it, worked out once (None: not all real outputs / real inputs)
        self._get_plans: dict[tuple[int, ...], Any] = {}
        self._set_plans: dict[tuple[int, ...], tuple[str, ...] | None] = {}
        self.block: Block | None = None
        self._init_error: str | None = None
        self._initializing = False
        self._params_of_block: dict[str, Any] | None = None  # the parameter values self.block was built from
        self._initialized_from: dict[str, Any] | None = None  # parameters and inputs of the last initialize()
        for port in spec.params:
            self._register(port, Fmi2Causality.parameter, Fmi2Variability.fixed)
        for port in spec.inputs:
            self._register(port, Fmi2Causality.input, _signal_variability(port))
        for port in spec.outputs:
            self._register(port, Fmi2Causality.output, _signal_variability(port))
        self._out_index = {vr: i for i, vr in enumerate(self._out_vrs)}
        # the FMI names of each input port, once (Port.fmi_names is a property)
        self._inputs = [(p, tuple(p.fmi_names)) for p in spec.inputs]
        # every real vector input's elements in one array per step: where each port's view lies
        self._vector_names = [n for p, names in self._inputs if p.kind == "real" and p.size > 1 for n in names]
        self._input_plan, a = [], 0
        for p, names in self._inputs:
            vector = p.kind == "real" and p.size > 1
            self._input_plan.append((p, names, slice(a, a + p.size) if vector else None))
            a += p.size if vector else 0

    # -- variable registration ------------------------------------------
    def _register(self, port: Port, causality: Fmi2Causality, variability: Fmi2Variability) -> None:
        default = port.default_value()
        elements = np.atleast_1d(default) if port.kind == "real" else [default]
        for index, (name, start) in enumerate(zip(port.fmi_names, elements)):
            kwargs = dict(causality=causality, variability=variability,
                          description=f"[{port.unit}] {port.description}", start=_scalar(port, start))
            if causality == Fmi2Causality.output:
                # the block computes its outputs in initialize(), from parameters and
                # inputs: "approx" with the default-initialised value as the start
                # (written by to_xml); a string (an image) has no useful start
                initial = Fmi2Initial.calculated if port.kind == "string" else Fmi2Initial.approx
                if initial == Fmi2Initial.calculated:
                    kwargs["start"] = None
                kwargs.update(initial=initial, getter=self._output_getter(port, index))
            else:
                self._values[name] = kwargs["start"]
                kwargs.update(getter=self._getter(name), setter=self._setter(name))
            variable = _VARIABLE[port.kind](name, **kwargs)
            self.register_variable(variable)
            if port.kind == "real" and causality == Fmi2Causality.output:
                self._out_vrs.append(variable.value_reference)
            elif port.kind == "real":
                self._in_names[variable.value_reference] = name

    def _getter(self, name: str):
        return lambda: self._values[name]

    def _output_getter(self, port: Port, index: int):
        name = port.name
        if port.kind == "real" and port.size > 1:
            return lambda: float(self._out[name][index])
        return lambda: _scalar(port, self._out[name])

    def _setter(self, name: str):
        def set_value(value: Any) -> None:
            self._values[name] = value
        return set_value

    # -- FMI access, the per-step hot path ------------------------------------
    def get_real(self, vrs: list[int]) -> list[float]:
        """fmi2GetReal: outputs from one flat copy per step, others through their getters."""
        if self._initializing:
            self._initialize_block()
        key = tuple(vrs)
        pick = self._get_plans.get(key, _UNPLANNED)
        if pick is _UNPLANNED:
            pick = self._plan(self._get_plans, key, self._pick(key))
        if pick is None:  # an input, a parameter or another type: pythonfmu's checked path
            return super().get_real(vrs)
        return pick(self._flat if self._flat is not None else self._flatten())

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """fmi2SetReal: inputs and parameters stored by FMI name."""
        key = tuple(vrs)
        names = self._set_plans.get(key, _UNPLANNED)
        if names is _UNPLANNED:
            known = self._in_names
            names = self._plan(self._set_plans, key,
                               tuple(known[vr] for vr in key) if all(vr in known for vr in key) else None)
        if names is None:  # an output or another type: pythonfmu's path raises the TypeError
            super().set_real(vrs, values)
            return
        store = self._values
        for name, value in zip(names, values):
            store[name] = value

    def _pick(self, vrs: tuple[int, ...]) -> Any:
        """A function of the flat outputs answering ``vrs`` (a fresh list), or None."""
        index = self._out_index
        if not all(vr in index for vr in vrs):
            return None
        positions = [index[vr] for vr in vrs]
        if positions == list(range(len(index))):
            return list.copy  # every real output in order: what a recorder reads
        if len(positions) == 1:
            i = positions[0]
            return lambda flat: [flat[i]]
        get = operator.itemgetter(*positions)
        return lambda flat: list(get(flat))

    @staticmethod
    def _plan(plans: dict, key: tuple[int, ...], plan: Any) -> Any:
        if len(plans) >= _MAX_PLANS:  # a tool reading ever new lists: keep the memory bounded
            plans.clear()
        plans[key] = plan
        return plan

    def _flatten(self) -> list[float]:
        # every real output element as a float, once per step (the master reads the
        # connected ones after each step and the recorded ones at each output time)
        flat_array = getattr(self._out, "flat", None)  # FlatOutputs: one array, in the spec's order
        if flat_array is not None and flat_array.size == len(self._out_vrs):
            self._flat = flat_array.tolist()
            return self._flat
        flat: list[float] = []
        for port in self.block_class.spec.outputs:
            if port.kind == "real":
                value = self._out[port.name]
                if type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 1:
                    flat += value.tolist()  # what blocks return: one C call, no copy of the array
                elif port.size > 1:
                    flat += np.asarray(value, dtype=float).reshape(-1).tolist()
                else:
                    flat.append(float(value))
        if len(flat) != len(self._out_vrs):
            raise RpoError(f"block {self.block_class.spec.name}: {len(flat)} real output values "
                           f"for {len(self._out_vrs)} declared elements")
        self._flat = flat
        return flat

    # -- the model description (FMU build only) ------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None):
        """pythonfmu's model description, with units and initialised start values.

        Called once, by the FMU build: the block is initialised with default
        parameters and inputs so that the outputs' start values are the values
        the FMU starts from (:func:`rpo.fmus._describe.initial_outputs`).

        Raises
        ------
        UnitError
            A port or parameter of the block declares an unknown unit.
        """
        saved = self._out
        self._out, self._flat = initial_outputs(self.block_class), None
        try:
            root = super().to_xml(model_options or {})
        finally:
            self._out, self._flat = saved, None
        return complete(root, self.block_class.spec)

    # -- in-process access by FMI name (tests, debugging) --------------------
    def variable_names(self) -> list[str]:
        """Every FMI scalar variable name, in value-reference order."""
        return [v.name for v in self.vars.values()]

    def value(self, name: str) -> Any:
        """Current value of an FMI variable, as a master would read it."""
        return self._by_name(name).getter()

    def set_value(self, name: str, value: Any) -> None:
        """Set an input or parameter, as a master would."""
        self._by_name(name).setter(value)

    def _by_name(self, name: str):
        for var in self.vars.values():
            if var.name == name:
                return var
        raise KeyError(f"{self.instance_name} has no variable {name!r}")

    # -- values between FMI scalars and block ports -----------------------
    def _gather(self, ports: Any) -> dict[str, Any]:
        # ports: Port objects, or (port, FMI names) pairs as in self._inputs
        values = self._values
        pairs = (p if type(p) is tuple else (p, p.fmi_names) for p in ports)
        return {p.name: np.array([values[n] for n in names], dtype=float) if p.size > 1
                else values[names[0]] for p, names in pairs}

    def _scatter(self, values: dict[str, Any]) -> None:
        missing = self._out.keys() - values.keys()
        if missing:
            raise RpoError(f"block {self.block_class.spec.name} returned no value for {sorted(missing)}")
        self._out, self._flat = values, None

    # -- FMI life cycle ---------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._t0 = float(start_time)

    def enter_initialization_mode(self) -> None:
        self._initializing = True

    def exit_initialization_mode(self) -> None:
        self._initializing = False
        self._initialize_block()

    def get_integer(self, vrs: list[int]) -> list[int]:
        if self._initializing:
            self._initialize_block()
        return super().get_integer(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        if self._initializing:
            self._initialize_block()
        return super().get_boolean(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        if self._initializing:
            self._initialize_block()
        return super().get_string(vrs)

    def _initialize_block(self) -> None:
        """Build and initialise the block from the values set, unless done from the same values."""
        if self._initialized_from == self._values:
            return
        spec = self.block_class.spec
        params = {n: self._values[n] for p in spec.params for n in p.fmi_names}
        self._init_error, self._initialized_from = None, dict(self._values)
        try:
            if self.block is None or params != self._params_of_block:
                self.block, self._params_of_block = self.block_class(self._gather(spec.params)), params
            self._scatter(self.block.initialize(self._t0, self._checked_inputs()))
        except RpoError as exc:
            # A Python exception here would surface as a bare "fatal" with no message
            # (pythonfmu drops the log queue), so log it with error status and refuse
            # every step: the master sees the message and stops cleanly.
            self.block, self._params_of_block = None, None
            self._init_error = f"{self.instance_name}: {exc}"
            self.log(self._init_error, Fmi2Status.error)

    def terminate(self) -> None:
        # the getters' closures make each instance a reference cycle that only the cyclic
        # GC frees, at some later collection; dropping the block now frees its buffers
        # (the camera's renderer, the estimator's filters) when the master terminates
        self.block = None

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._init_error is not None:
            self.log(self._init_error, Fmi2Status.error)
            return False
        try:
            self._scatter(self.block.step(current_time, step_size, self._checked_inputs()))
        except RpoError as exc:
            self.log(f"{self.instance_name} at t={current_time:.6g} s: {exc}", Fmi2Status.error)
            return False
        return True

    def _checked_inputs(self) -> dict[str, Any]:
        # hot path (every step): every real vector element goes from the FMI scalars into
        # one fresh array, checked with a single sum, and each port gets its view of it
        # (one np.array instead of one per port: ~1 us a port); other kinds through
        # blocks.ports.coerce. A block that accepts bad inputs flags them itself.
        values, accepts_bad = self._values, self.block_class.accepts_bad_inputs
        flat = np.array([values[n] for n in self._vector_names], dtype=float)
        if not accepts_bad and not math.isfinite(flat.sum()):
            return self._checked_by_port()  # NaN or inf (or an overflowing sum): say which port
        out = {}
        for port, names, view in self._input_plan:
            if view is not None:
                out[port.name] = flat[view]
            else:
                out[port.name] = values[names[0]] if accepts_bad else coerce(port, values[names[0]])
        return out

    def _checked_by_port(self) -> dict[str, Any]:
        values, out = self._values, {}
        for port, names in self._inputs:
            if port.kind == "real" and port.size > 1:
                vals = [values[n] for n in names]
                if not math.isfinite(sum(vals)):  # NaN or inf anywhere propagates to the sum
                    raise PortError(f"{port.name}: not finite: {vals}")
                out[port.name] = np.array(vals, dtype=float)
            else:
                out[port.name] = coerce(port, values[names[0]])
        return out


def _signal_variability(port: Port) -> Fmi2Variability:
    return Fmi2Variability.continuous if port.kind == "real" else Fmi2Variability.discrete


def _scalar(port: Port, value: Any) -> Any:
    if port.kind == "real":
        return float(value)
    if port.kind == "integer":
        return int(value)
    if port.kind == "boolean":
        return bool(value)
    return value.decode() if isinstance(value, bytes) else str(value)
