"""FMI 2 value access through ctypes buffers prepared once per list of value references.

FMPy's ``getReal(vrs)`` builds two ctypes arrays and passes through a Python
logging wrapper on every call. The master reads and writes the same few lists
(one per connection route and FMI type, one per recorded slave and type) every
tick, so :class:`ValueAccess` builds the value-reference array and the value
buffer of each list once and calls the FMU's C function directly. Values and
errors are the same as FMPy's: a status above ``fmi2Warning`` raises
:class:`fmpy.fmi1.FMICallException` naming the function.
"""

from __future__ import annotations

from ctypes import c_char_p, c_double, c_int, c_uint
from typing import Any, Callable, Sequence

from fmpy.fmi1 import FMICallException

#: FMI 2 type -> the ctypes type of one value (fmi2Boolean is an int)
CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}
_WARNING = 1


class ValueAccess:
    """Get and set one FMU instance's variables by type and value references.

    Parameters
    ----------
    fmu : fmpy.fmi2.FMU2Slave
        An instantiated FMU (its ``component`` handle is read at each call).
    """

    def __init__(self, fmu: Any) -> None:
        self._fmu = fmu
        self._get = {kind: fmu._functions[f"fmi2Get{kind}"] for kind in CTYPES}
        self._set = {kind: fmu._functions[f"fmi2Set{kind}"] for kind in CTYPES}
        self._do_step = fmu._functions["fmi2DoStep"]
        self._get_plans: dict[tuple, tuple] = {}
        self._set_plans: dict[tuple, tuple] = {}

    def get(self, kind: str, vrs: Sequence[int]) -> list[Any]:
        """Values of ``vrs`` (floats, ints, or bytes for ``String``)."""
        key = (kind, tuple(vrs))
        plan = self._get_plans.get(key)
        if plan is None:
            plan = self._get_plans[key] = _plan(kind, key[1])
        vr_array, n, buffer = plan
        status = self._get[kind](self._fmu.component, vr_array, n, buffer)
        if status > _WARNING:
            raise FMICallException(function=f"fmi2Get{kind}", status=status)
        return buffer[:]

    def set(self, kind: str, vrs: Sequence[int], values: list[Any]) -> None:
        """Set ``vrs`` to ``values`` (already converted to the type's Python form)."""
        key = (kind, tuple(vrs))
        plan = self._set_plans.get(key)
        if plan is None:
            plan = self._set_plans[key] = _plan(kind, key[1])
        vr_array, n, buffer = plan
        buffer[:] = values
        status = self._set[kind](self._fmu.component, vr_array, n, buffer)
        if status > _WARNING:
            raise FMICallException(function=f"fmi2Set{kind}", status=status)

    def getter(self, kind: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        """A function of no arguments doing :meth:`get` ``(kind, vrs)``, bound once.

        The hot path of the master: the instance handle, the C function and the
        buffers are looked up here, not at every call (valid until the
        instance is freed).
        """
        fn, component, function = self._get[kind], self._fmu.component, f"fmi2Get{kind}"
        vr_array, n, buffer = _plan(kind, tuple(vrs))

        def get() -> list[Any]:
            status = fn(component, vr_array, n, buffer)
            if status > _WARNING:
                raise FMICallException(function=function, status=status)
            return buffer[:]
        return get

    def setter(self, kind: str, vrs: Sequence[int]) -> Callable[[list[Any]], None]:
        """A function of the values doing :meth:`set` ``(kind, vrs, values)``, bound once."""
        fn, component, function = self._set[kind], self._fmu.component, f"fmi2Set{kind}"
        vr_array, n, buffer = _plan(kind, tuple(vrs))

        def put(values: list[Any]) -> None:
            buffer[:] = values
            status = fn(component, vr_array, n, buffer)
            if status > _WARNING:
                raise FMICallException(function=function, status=status)
        return put

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep(t, h)``, no FMU state kept before ``t`` (as FMPy's default)."""
        status = self._do_step(self._fmu.component, t, h, 1)
        if status > _WARNING:
            raise FMICallException(function="fmi2DoStep", status=status)


def _plan(kind: str, vrs: tuple[int, ...]) -> tuple:
    n = len(vrs)
    return (c_uint * n)(*vrs), n, (CTYPES[kind] * n)()
