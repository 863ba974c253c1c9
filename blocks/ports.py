"""The one declaration of a block's inputs, outputs and parameters.

A block declares a :class:`BlockSpec` once. From it:

* ``fmus/_expose.py`` registers the FMI variables (vectors as structured names
  ``r_TC_H[1]`` ... ``r_TC_H[3]``, the unit written into the description),
* ``docs`` tables are generated (:meth:`BlockSpec.markdown_table`),
* the master checks connections by name, causality and size.

Values cross a block boundary as plain Python: a ``real`` port of size 1 is a
``float``, of size n an ``(n,)`` float ndarray; ``integer`` is ``int``,
``boolean`` is ``bool``, ``string`` is ``str``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar, Mapping

import numpy as np

from rpo.blocks.errors import ParameterError, PortError, StateError

KINDS = ("real", "integer", "boolean", "string")


class _Declared:
    """Behaviour shared by :class:`Port` and :class:`Param`."""

    name: str
    size: int
    kind: str
    default: Any

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"port {self.name}: kind {self.kind!r} not in {KINDS}")
        if self.size < 1:
            raise ValueError(f"port {self.name}: size {self.size} < 1")
        if self.kind != "real" and self.size != 1:
            raise ValueError(f"port {self.name}: only real ports may be vectors")

    @cached_property
    def fmi_names(self) -> list[str]:
        """FMI scalar variable names (structured ``name[i]`` for vectors)."""
        if self.size == 1:
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(self.size)]

    def default_value(self) -> Any:
        """The default as a block value (a scalar default fills a vector)."""
        default = self.default
        if self.kind == "real" and self.size > 1 and np.ndim(default) == 0:
            default = np.full(self.size, float(default))
        return coerce(self, default, check_finite=False)


@dataclass(frozen=True)
class Port(_Declared):
    """One input or output of a block.

    Parameters
    ----------
    name : str
        Symbol with subscripts and frame in the paper's order, e.g. ``r_CT_C``.
    unit : str
        SI unit, ``"1"`` for dimensionless.
    size : int
        Number of scalar elements (1 for a scalar).
    description : str
        One line: what the value is, in which frame.
    default : float, sequence or str
        Start value (inputs: the value held until something is connected).
    kind : str
        One of ``real``, ``integer``, ``boolean``, ``string``.
    """

    name: str
    unit: str
    size: int = 1
    description: str = ""
    default: Any = 0.0
    kind: str = "real"


@dataclass(frozen=True)
class Param(_Declared):
    """A block parameter. Note the order: the default comes before the description.

    Parameters
    ----------
    name, unit, size, kind
        As for :class:`Port`.
    default : float, sequence, int, bool or str
        Value used when the system file does not set one.
    description : str
        One line, citing the paper's equation where there is one.
    lower, upper : float, optional
        Inclusive bounds on every element; ``None`` for unbounded.
    positive : bool
        Shorthand for a strictly positive value (mass, gains, step sizes).
    """

    name: str
    unit: str
    size: int = 1
    default: Any = 0.0
    description: str = ""
    kind: str = "real"
    lower: float | None = None
    upper: float | None = None
    positive: bool = False


def coerce(port: Port | Param, value: Any, check_finite: bool = True) -> Any:
    """Convert ``value`` to the Python form of ``port`` and check it.

    Raises
    ------
    PortError
        Wrong size, not convertible, or (for reals) not finite.
    """
    if port.kind == "real" and port.size == 1 and type(value) is float:
        # fast path: most scalar inputs arrive as floats from the FMU wrapper
        if check_finite and not math.isfinite(value):
            raise PortError(f"{port.name}: not finite: {value}")
        return value
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (port.size,) \
            and port.kind == "real" and port.size > 1:
        # fast path: vectors arrive as float arrays of the right size (asarray/reshape below cost ~3 us)
        if check_finite and not math.isfinite(value.sum()):
            raise PortError(f"{port.name}: not finite: {value.tolist()}")
        return value.copy()
    if port.kind == "string":
        if isinstance(value, bytes):
            value = value.decode()
        if not isinstance(value, str):
            raise PortError(f"{port.name}: expected a string, got {type(value).__name__}")
        return value
    if port.kind == "boolean":
        return bool(value)
    if port.kind == "integer":
        try:
            return int(value)
        except (TypeError, ValueError):
            raise PortError(f"{port.name}: expected an integer, got {value!r}") from None
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise PortError(f"{port.name}: expected {port.size} real value(s), got {value!r}") from None
    if arr.size != port.size:
        raise PortError(f"{port.name}: expected {port.size} value(s), got {arr.size}")
    if check_finite and not math.isfinite(arr.sum()):  # one sum: NaN/inf anywhere propagates
        raise PortError(f"{port.name}: not finite: {arr.tolist()}")
    return float(arr[0]) if port.size == 1 else arr.copy()


@dataclass(frozen=True)
class BlockSpec:
    """Everything a block shows to the outside world."""

    name: str
    doc: str
    inputs: tuple[Port, ...] = ()
    outputs: tuple[Port, ...] = ()
    params: tuple[Param, ...] = ()
    _index: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        seen: set[str] = set()
        for port in (*self.inputs, *self.outputs, *self.params):
            if port.name in seen:
                raise ValueError(f"block {self.name}: port name {port.name!r} declared twice")
            seen.add(port.name)
            self._index[port.name] = port

    @cached_property
    def real_outputs(self) -> tuple[str, ...]:
        """Names of the ``real`` output ports: those checked to be finite."""
        return tuple(p.name for p in self.outputs if p.kind == "real")

    def port(self, name: str) -> Port:
        """Look a port or parameter up by name."""
        try:
            return self._index[name]
        except KeyError:
            raise PortError(f"block {self.name} has no port or parameter {name!r}") from None

    def resolve_params(self, values: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Defaults overlaid with ``values``, every one checked.

        All problems are gathered and raised together in one
        :class:`ParameterError` (one line per problem).
        """
        values = dict(values or {})
        problems = [f"unknown parameter {k!r}" for k in values if k not in {p.name for p in self.params}]
        out: dict[str, Any] = {}
        for p in self.params:
            raw = values.get(p.name, p.default)
            try:
                v = coerce(p, raw)
            except PortError as exc:
                problems.append(str(exc))
                continue
            problems.extend(_bound_problems(p, v))
            out[p.name] = v
        if problems:
            raise ParameterError(f"block {self.name}: " + "; ".join(problems))
        return out

    def markdown_table(self) -> str:
        """The block's variable table for the docs."""
        rows = ["| causality | name | kind | size | unit | default | description |",
                "|---|---|---|---|---|---|---|"]
        for causality, ports in (("input", self.inputs), ("output", self.outputs), ("parameter", self.params)):
            for p in ports:
                default = p.default if p.kind != "string" else repr(p.default)[:20]
                rows.append(f"| {causality} | `{p.name}` | {p.kind} | {p.size} | {p.unit} | {default} | {p.description} |")
        return "\n".join(rows)


def _bound_problems(p: Param, v: Any) -> list[str]:
    if p.kind not in ("real", "integer"):
        return []
    arr = np.atleast_1d(np.asarray(v, dtype=float))
    out = []
    if p.positive and np.any(arr <= 0):
        out.append(f"{p.name} must be > 0, got {_fmt(v)}")
    if p.lower is not None and np.any(arr < p.lower):
        out.append(f"{p.name} must be >= {p.lower}, got {_fmt(v)}")
    if p.upper is not None and np.any(arr > p.upper):
        out.append(f"{p.name} must be <= {p.upper}, got {_fmt(v)}")
    return out


def _fmt(v: Any) -> str:
    return str(np.round(v, 6).tolist()) if isinstance(v, np.ndarray) else repr(v)


class Block:
    """Base class of every block: a discrete-time system with held inputs.

    Contract (the FMU wrapper and the master rely on it):

    * ``__init__(params)`` validates parameters (``ParameterError``) and
      builds whatever does not change during a run.
    * ``initialize(t0, u)`` sets the state at ``t0`` and returns the outputs
      at ``t0``.
    * ``step(t, dt, u)`` advances from ``t`` to ``t + dt`` with the inputs
      ``u`` held constant (zero-order hold) and returns the outputs at
      ``t + dt``.

    ``u`` and the returned mapping hold every port of the spec, in the Python
    form described in the module docstring.

    Every subclass's ``initialize`` and ``step`` are wrapped once, at class
    creation, by :func:`check_outputs`: a real output that is NaN or inf raises
    :class:`~rpo.blocks.errors.StateError` naming the block, the port and the
    time. A block thus stops at the step where its state went bad, not the
    block downstream that reads it first; no block can skip the check.
    """

    spec: ClassVar[BlockSpec]
    #: True for blocks that treat NaN/inf/unreadable inputs as data (a flag and a
    #: coast, e.g. the estimator and the controller) and coerce their inputs in
    #: ``step`` themselves: the FMU wrapper then hands the values over unchecked
    #: instead of answering fmi2Discard.
    accepts_bad_inputs: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in ("initialize", "step"):
            method = cls.__dict__.get(name)
            if method is not None and not getattr(method, "_checks_outputs", False):
                setattr(cls, name, _checking_outputs(method, name))

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        self.params = self.spec.resolve_params(params)

    def initialize(self, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
        raise NotImplementedError

    def step(self, t: float, dt: float, u: Mapping[str, Any]) -> dict[str, Any]:
        raise NotImplementedError


class FlatOutputs(dict):
    """Outputs whose real ports are views into one float64 array, :attr:`flat`.

    A block may return this from ``initialize``/``step`` when it computes all
    its real outputs into one array: ``flat`` holds every real output element
    in the order of ``spec.outputs``. The output check then sums ``flat`` once
    and the FMU wrapper reads it with one ``tolist`` (per port, both cost ~10
    us a step for the dynamics' 16 ports). Built as a dict (``dict``'s own
    constructor: no Python-level ``__init__`` on the hot path), then ``flat``
    set: ``y = FlatOutputs(pairs); y.flat = array``, each real port's value a
    view of ``array``. Setting an item drops ``flat``: it would no longer say
    what the mapping holds.
    """

    __slots__ = ("flat",)  # unset reads as absent: getattr(y, "flat", None) is None

    def __setitem__(self, key: str, value: Any) -> None:
        self.flat = None
        super().__setitem__(key, value)

    def update(self, *args: Any, **kwargs: Any) -> None:
        """``dict.update``, dropping :attr:`flat`."""
        self.flat = None
        super().update(*args, **kwargs)


def check_outputs(spec: BlockSpec, y: Mapping[str, Any], t: float, t_start: float | None = None) -> None:
    """Raise if a real output of a block is NaN or inf.

    Parameters
    ----------
    spec : BlockSpec
        The block's declaration (its name and output ports).
    y : mapping
        Outputs by port name; ports missing from it are not checked.
    t : float
        Time of the outputs [s].
    t_start : float, optional
        Start of the step that produced them [s]; ``None`` for initial outputs.

    Raises
    ------
    StateError
        Naming the block, the first non-finite port with its value, the others and the time.
    """
    if _all_finite(spec.real_outputs, y):
        return
    bad = [name for name in spec.real_outputs if name in y and not _finite(y[name])]
    when = f"t={t:.6g} s" + (" (initial outputs)" if t_start is None else f", the end of the step from t={t_start:.6g} s")
    value = np.atleast_1d(np.asarray(y[bad[0]], dtype=float)).tolist()
    also = f" (also not finite: {', '.join(bad[1:])})" if len(bad) > 1 else ""
    raise StateError(f"block {spec.name}: output {bad[0]} not finite at {when}: {value}{also}")


def _all_finite(names: tuple[str, ...], y: Mapping[str, Any]) -> bool:
    # the hot path (every step of every block): one concatenation and one sum instead
    # of a numpy call per port; NaN and inf propagate into the sum, and an overflow
    # of the sum itself (values near 1e308) falls through to the exact check per port
    flat = getattr(y, "flat", None)  # FlatOutputs: the one array already holds them all
    if flat is not None and math.isfinite(flat.sum()):
        return True
    arrays = []
    for name in names:
        value = y.get(name)
        if type(value) is np.ndarray:
            arrays.append(value)
        elif value is not None and not _finite(value):
            return False
    if not arrays or math.isfinite(np.concatenate(arrays, axis=None).sum()):
        return True
    return all(_finite(v) for v in arrays)


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    return bool(np.isfinite(value).all())


def _checking_outputs(method: Any, name: str) -> Any:
    # the one place where every block's outputs are checked: the FMU wrapper, the
    # in-process master and direct callers all go through the block's own method
    if name == "initialize":
        @functools.wraps(method)
        def checked(self: Block, t0: float, u: Mapping[str, Any]) -> dict[str, Any]:
            y = method(self, t0, u)
            check_outputs(self.spec, y, t0)
            return y
    else:
        @functools.wraps(method)
        def checked(self: Block, t: float, dt: float, u: Mapping[str, Any]) -> dict[str, Any]:
            y = method(self, t, dt, u)
            check_outputs(self.spec, y, t + dt, t)
            return y
    checked._checks_outputs = True
    return checked
