"""No Python exception may leave an FMI entry point of an rpo FMU.

pythonfmu 0.7's C wrapper (``PySlaveInstance.cpp``) is not memory-safe when
the Python method it calls raises. ``handle_py_exception`` then releases the
instance, its class and its log queue (``cleanPyObject``: ``Py_XDECREF`` of
``pInstance_``, ``pClass_``, ``pMessages_``) without clearing the pointers,
and answers ``fmi2Fatal``. The instance is freed at once; the master's next
``fmi2Terminate`` calls a method on the freed object and ``fmi2FreeInstance``
releases all three a second time. The result is a use-after-free and a double
free that show up later, at a garbage collection or at interpreter exit, as a
segfault or glibc's "corrupted double-linked list" (exit 134). Any exception
triggers it: a ``ValueError`` deep in numpy, an ``OverflowError`` from an
absurd state, a ``TypeError`` from pythonfmu's own ``get_real`` on a value
reference of another type, a ``KeyboardInterrupt`` from Ctrl-C.

:class:`GuardedSlave` wraps every entry point the wrapper calls (those
defined by pythonfmu and any override in a subclass) so that an exception is
logged through the FMI logger with status ``error`` and the call returns a
value the wrapper handles safely: ``False`` from ``do_step`` (the wrapper
answers ``fmi2Discard``), placeholders of the right length and type from a
getter, ``None`` elsewhere. The instance then refuses every further step, as
its state may be half updated. The master reads the error from the log
(``rpo.systems.master.slaves``); an interruption is logged with the word
``KeyboardInterrupt`` so the master re-raises it as one instead of blaming the
FMU.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Callable

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

__all__ = ["GuardedSlave", "ENTRY_POINTS"]


def _none(args: tuple) -> None:
    return None


def _placeholders(value: Any) -> Callable[[tuple], list]:
    # the wrapper reads exactly len(vrs) items from the returned list: fewer would crash it
    return lambda args: [value] * len(args[0])


#: FMI entry point -> (FMI function name, the value returned when the call fails)
ENTRY_POINTS: dict[str, tuple[str, Callable[[tuple], Any]]] = {
    "setup_experiment": ("fmi2SetupExperiment", _none),
    "enter_initialization_mode": ("fmi2EnterInitializationMode", _none),
    "exit_initialization_mode": ("fmi2ExitInitializationMode", _none),
    "do_step": ("fmi2DoStep", lambda args: False),
    "terminate": ("fmi2Terminate", _none),
    "get_real": ("fmi2GetReal", _placeholders(math.nan)),
    "get_integer": ("fmi2GetInteger", _placeholders(0)),
    "get_boolean": ("fmi2GetBoolean", _placeholders(False)),
    "get_string": ("fmi2GetString", _placeholders("")),
    "set_real": ("fmi2SetReal", _none),
    "set_integer": ("fmi2SetInteger", _none),
    "set_boolean": ("fmi2SetBoolean", _none),
    "set_string": ("fmi2SetString", _none),
}


class GuardedSlave(Fmi2Slave):
    """A pythonfmu slave whose FMI entry points never raise."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name, (function, fallback) in ENTRY_POINTS.items():
            method = getattr(cls, name)
            if not getattr(method, "_rpo_guarded", False):
                setattr(cls, name, _guarded(method, function, fallback))

    #: set by the first failed entry point: every later step is refused with it
    _rpo_failure: str | None = None


def _guarded(method: Callable, function: str, fallback: Callable[[tuple], Any]) -> Callable:
    @functools.wraps(method)
    def entry_point(self: GuardedSlave, *args: Any) -> Any:
        if function == "fmi2DoStep" and self._rpo_failure is not None:
            self.log(self._rpo_failure, Fmi2Status.error)
            return False
        try:
            return method(self, *args)
        except BaseException as exc:  # noqa: BLE001 - see the module docstring: raising here corrupts the heap
            self._rpo_failure = _describe(self, function, args, exc)
            self.log(self._rpo_failure, Fmi2Status.error)
            return fallback(args)

    entry_point._rpo_guarded = True
    return entry_point


def _describe(slave: GuardedSlave, function: str, args: tuple, exc: BaseException) -> str:
    at = f" at t={args[0]:.6g} s" if function == "fmi2DoStep" else ""
    if isinstance(exc, KeyboardInterrupt):
        # the master turns this word back into a KeyboardInterrupt (not the FMU's fault)
        return f"{slave.instance_name}{at}: interrupted (KeyboardInterrupt) during {function}"
    text = " ".join(str(exc).split()) or "no message"  # one line
    return f"{slave.instance_name}{at}: {function} failed: {type(exc).__name__}: {text}"
