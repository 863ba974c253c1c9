"""One FMU instance on FMPy's ``FMU2Slave``, with its life cycle made safe.

:class:`Slave` owns the extracted FMU folder, the FMI instance and the FMU's
log. Every FMI failure becomes an :class:`~systems.errors.FmuStepError` that
names the component, the time and the FMU's last log message. :func:`open_slaves`
is a context manager that always calls ``terminate()`` and ``freeInstance()``
on every instance, also on error paths (skipping them can corrupt memory at
interpreter exit), except on one that answered ``fmi2Fatal`` (FMI allows no
further call; see :meth:`Slave.close`).
"""

from __future__ import annotations

import functools
import shutil
import signal
import sys
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

from rpo.systems.errors import FmuStepError
from rpo.systems.fmu_check import check_fmu
from rpo.systems.master.values import ValueAccess
from rpo.systems.structure import Component

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class Slave:
    """A co-simulation FMU instance.

    Parameters
    ----------
    component : Component
        Name, FMU file and parameters from the system structure.
    """

    def __init__(self, component: Component) -> None:
        self.name = component.name
        self.component = component
        md = check_fmu(component.fmu)  # refused in one line before extraction and fmi2Instantiate
        self.variables = {v.name: v for v in md.modelVariables}
        self.log: list[str] = []
        self._dir = tempfile.mkdtemp(prefix="rpo-fmu-")  # named: a leak would be easy to spot
        try:
            extract(str(component.fmu), unzipdir=self._dir)
            self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._dir,
                                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        except BaseException:
            # a full disk, a missing binary or a wrong modelIdentifier fails here: there is no
            # Slave to close, so the extracted folder goes now (SIGTERM/SIGINT included)
            shutil.rmtree(self._dir, ignore_errors=True)
            raise
        self._state = "loaded"
        self._fatal = False
        self.t = 0.0
        self.steps = 0
        #: counts the calls that may change the outputs (steps, sets, initialisation):
        #: a reader that saw the same count may reuse the values it read
        self.changes = 0
        self._values: ValueAccess | None = None
        self._do_step: Any = None

    # -- life cycle -----------------------------------------------------------
    def instantiate(self) -> None:
        self._callbacks = fmi2CallbackFunctions()  # kept on self: C holds the pointer
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        with _sigint_held():
            self._call("fmi2Instantiate", self._fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
            self._state = "instantiated"
        # FMPy's per-call wrappers log each call when asked to (fmiCallLogger): keep them then
        self._values = ValueAccess(self._fmu) if self._fmu.fmiCallLogger is None else None
        # fmi2DoStep itself, bound once: the call made most often
        self._do_step = self._fmu._functions["fmi2DoStep"] if self._values is not None else None
        self._component = self._fmu.component

    def setup(self, start_time: float) -> None:
        self.t = start_time
        self._call("fmi2SetupExperiment", self._fmu.setupExperiment, startTime=start_time)
        self.set(self.component.params)

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
        self._state = "initializing"

    def exit_initialization(self) -> None:
        n_log = len(self.log)
        self.changes += 1
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        self._state = "stepping"
        # an FMU that logged an error while initialising has failed even if it returned OK
        errors = [m for m in self.log[n_log:] if m.startswith(("[error]", "[fatal]"))]
        if errors:
            raise FmuStepError(self.name, self.t, "fmi2ExitInitializationMode", "error", errors)

    def do_step(self, t: float, h: float) -> None:
        self.t = t
        n_log = len(self.log)
        self.changes += 1
        try:  # inline rather than through _call: this is the per-step hot path
            if self._do_step is not None:
                status = self._do_step(self._component, t, h, 1)  # no state kept before t
                if status > 1:  # above fmi2Warning: as FMPy's doStep raises it
                    raise FMICallException(function="fmi2DoStep", status=status)
            else:
                self._fmu.doStep(t, h)
        except Exception as exc:  # noqa: BLE001 - becomes an FmuStepError with the FMU's log
            raise self._error("fmi2DoStep", exc, n_log) from None
        self.steps += 1

    def close(self) -> None:
        """Terminate (if initialised) and free the instance; never raises.

        After ``fmi2Fatal`` nothing is called, also when one of the calls here
        answers it: FMI 2.0 allows no call on such an instance, and pythonfmu
        0.7 has by then released its Python object, so ``fmi2Terminate`` would
        use freed memory and ``fmi2FreeInstance`` free it twice (heap
        corruption at exit). The instance is left allocated.

        Right before ``fmi2FreeInstance`` one empty call delivers the messages
        still queued on the FMU's Python side: pythonfmu 0.7's
        ``fmi2FreeInstance`` destroys the instance's logger before the instance,
        whose destructor then sends what is queued through the freed logger
        (a segfault). Every other pythonfmu call delivers the queue first.

        Then the library's pythonfmu state goes (:func:`end_pythonfmu_state`)
        and the library is unloaded, also after a failed ``fmi2Instantiate``.
        """
        if self._fatal:
            self._state = "loaded"
        if self._state in ("initializing", "stepping"):
            if self._closing_call(self._fmu.terminate):
                self._state = "terminated"
        if self._state == "instantiated":
            self._closing_call(self._fmu.setReal, [], [])  # FMI allows setters before initialisation
        elif self._state != "loaded" and any(v.type == "String" for v in self.variables.values()):
            # also releases the bytes of the last getString, which pythonfmu keeps until
            # the next getString or fmi2FreeInstance
            self._closing_call(self._fmu.getString, [])
        elif self._state != "loaded":
            self._closing_call(self._fmu.getReal, [])
        freed = False
        try:
            if self._state != "loaded":
                self._fmu.fmi2FreeInstance(self._fmu.component)
                freed = True
        except Exception:  # noqa: BLE001
            pass
        end_pythonfmu_state(self._fmu.dll)
        if freed or not self._fatal:  # a fatal instance stays allocated, and so does its library
            try:
                self._fmu.freeLibrary()
            except Exception:  # noqa: BLE001
                pass
        self._state = "closed"
        # pythonfmu puts each instance's resources folder at the head of sys.path and never
        # takes it out: a process that runs many FMUs would search hundreds of dead folders
        resources = str(Path(self._dir) / "resources")
        sys.path[:] = [p for p in sys.path if p != resources]
        sys.path_importer_cache.pop(resources, None)
        shutil.rmtree(self._dir, ignore_errors=True)

    def _closing_call(self, fn, *args) -> bool:
        """One call on the way out: never raises; True if it answered OK.

        An ``fmi2Fatal`` answer marks the instance fatal (``_state`` "loaded":
        nothing more is called on it, not even ``fmi2FreeInstance``).
        """
        if self._fatal:
            self._state = "loaded"
            return False
        try:
            fn(*args)
            return True
        except FMICallException as exc:
            if exc.status == 4:  # fmi2Fatal
                self._fatal, self._state = True, "loaded"
        except Exception:  # noqa: BLE001 - closing must go on whatever the FMU says
            pass
        return False

    # -- values -----------------------------------------------------------------
    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def type_of(self, name: str) -> str:
        return self.variables[name].type

    def set(self, values: dict[str, Any]) -> None:
        """Set variables by name, grouped by FMI type."""
        grouped: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            vrs, vals = grouped.setdefault(self.type_of(name), ([], []))
            vrs.append(self.vr(name))
            vals.append(value)
        for kind, (vrs, vals) in grouped.items():
            self.set_typed(kind, vrs, vals)

    def set_typed(self, kind: str, vrs: list[int], values: list[Any]) -> None:
        self.changes += 1
        if kind == "Real":
            values = [float(v) for v in values]
        elif kind in ("Integer", "Boolean"):
            values = [int(v) for v in values] if kind == "Integer" else [bool(v) for v in values]
        else:
            values = [v.decode() if isinstance(v, bytes) else str(v) for v in values]
        if self._values is None:
            setter = {"Real": self._fmu.setReal, "Integer": self._fmu.setInteger,
                      "Boolean": self._fmu.setBoolean, "String": self._fmu.setString}[kind]
            self._call(f"fmi2Set{kind}", setter, vrs, values)
        else:
            if kind == "String":
                values = [v.encode("utf-8") for v in values]
            self._call(f"fmi2Set{kind}", self._values.set, kind, vrs, values)

    def reader(self, kind: str, vrs: list[int]) -> Callable[[], list[Any]]:
        """A function of no arguments returning :meth:`get_typed` ``(kind, vrs)``.

        Bound once for a list the master reads every tick (a connection, a
        recorded slave): the same values and errors, without looking the
        buffers up at each call. Made after :meth:`instantiate`.
        """
        if self._values is None or not vrs:
            return functools.partial(self.get_typed, kind, list(vrs))
        get, log, function = self._values.getter(kind, vrs), self.log, f"fmi2Get{kind}"

        def read() -> list[Any]:
            n_log = len(log)
            try:
                values = get()
            except Exception as exc:  # noqa: BLE001 - every failure becomes an FmuStepError
                raise self._error(function, exc, n_log) from None
            if len(log) > n_log:
                self._raise_logged(function, n_log)
            return values
        read.floats = kind == "Real"  # ctypes doubles come back as Python floats
        return read

    def writer(self, kind: str, vrs: list[int]) -> Callable[[list[Any]], None]:
        """A function of the values doing :meth:`set_typed` ``(kind, vrs, values)``.

        Bound once, as :meth:`reader`. Real values go to C as they are (ctypes
        takes any real number, as ``float()`` would); other types through
        :meth:`set_typed`.
        """
        if self._values is None or kind != "Real" or not vrs:
            return functools.partial(self.set_typed, kind, list(vrs))
        put, log = self._values.setter(kind, vrs), self.log

        def write(values: list[Any]) -> None:
            self.changes += 1
            n_log = len(log)
            try:
                put(values)
            except Exception as exc:  # noqa: BLE001 - every failure becomes an FmuStepError
                raise self._error("fmi2SetReal", exc, n_log) from None
            if len(log) > n_log:
                self._raise_logged("fmi2SetReal", n_log)
        return write

    def get_typed(self, kind: str, vrs: list[int]) -> list[Any]:
        """Values of ``vrs`` of FMI type ``kind`` (``String`` as bytes)."""
        if not vrs:
            return []
        if self._values is not None:
            return self._call(f"fmi2Get{kind}", self._values.get, kind, vrs)
        getter = {"Real": self._fmu.getReal, "Integer": self._fmu.getInteger,
                  "Boolean": self._fmu.getBoolean, "String": self._fmu.getString}[kind]
        return list(self._call(f"fmi2Get{kind}", getter, vrs))

    # -- internals --------------------------------------------------------------
    def _on_log(self, component, instance_name, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        self.log.append(f"[{_STATUS[status] if 0 <= status < len(_STATUS) else status}] {text}")

    def _call(self, function: str, fn, *args, **kwargs):
        n_log = len(self.log)
        try:
            result = fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - every failure becomes an FmuStepError
            raise self._error(function, exc, n_log) from None
        if len(self.log) > n_log:
            self._raise_logged(function, n_log)
        return result

    def _raise_logged(self, function: str, n_log: int) -> None:
        """Raise if the FMU logged an error since the log had ``n_log`` lines."""
        if any(m.startswith(("[error]", "[fatal]")) for m in self.log[n_log:]):
            # rpo FMUs never raise into pythonfmu's wrapper (that corrupts the heap): a failed
            # getter or setter logs an error and returns fmi2OK with placeholder values
            raise self._error(function, None, n_log)

    def _error(self, function: str, exc: Exception | None, n_log: int) -> BaseException:
        """The exception for a failed call, given the log's length before it."""
        if any("KeyboardInterrupt" in m for m in self.log[n_log:]):
            # Ctrl-C landed in Python code the FMU ran (most often the imports of the first
            # fmi2Instantiate): the FMU reports it as its failure, but it is an interruption
            return KeyboardInterrupt(f"{self.name}: interrupted during {function}")
        if exc is None:
            return FmuStepError(self.name, self.t, function, "error", self.log)
        if isinstance(exc, FMICallException):
            self._fatal = self._fatal or exc.status == 4  # fmi2Fatal: see close()
            status = _STATUS[exc.status] if 0 <= exc.status < len(_STATUS) else str(exc.status)
            return FmuStepError(self.name, self.t, function, status, self.log)
        # ctypes / instantiate failures carry no FMI status
        return FmuStepError(self.name, self.t, function, "error", self.log + [str(exc)])


def end_pythonfmu_state(dll: Any) -> None:
    """Release a pythonfmu 0.7 library's interpreter state now, not at process exit.

    Each pythonfmu library holds a static ``std::shared_ptr<PyState>``, made
    by its first ``fmi2Instantiate``, and resets it in a function that runs
    when the library is unloaded (``onLibraryUnload`` ->
    ``finalizePythonInterpreter``). A library that is still loaded when the
    process exits runs that function *after* the C++ static destructors,
    which ``exit`` runs first: the reset then releases the shared_ptr's
    control block a second time, freed memory whose contents decide whether
    glibc aborts ("corrupted double-linked list", exit 134) or not. dlclose
    does not unload the first FMU library of a process: the later ones (the
    same pythonfmu binary) bind to its C++ unique symbols (``STB_GNU_UNIQUE``
    regex and make_shared statics), and glibc then keeps it to the end. An
    instance left after ``fmi2Fatal`` keeps its library loaded too. So
    the master calls the library's exported ``finalizePythonInterpreter``
    itself, once the instance is gone (it only joins an idle thread and
    frees the state; the exit-time call then finds the pointer empty). A
    library without it (not pythonfmu) is left alone.
    """
    try:
        finalize = dll.finalizePythonInterpreter
    except AttributeError:
        return
    finalize.argtypes, finalize.restype = [], None
    finalize()


@contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold Ctrl-C during the block, then deliver it to the previous handler.

    fmi2Instantiate runs the FMU's Python script, whose imports take seconds
    the first time: a KeyboardInterrupt raised there is caught by pythonfmu,
    which reports "Fatal py exception ... unknown error" (a signal's
    KeyboardInterrupt carries no value) and fails the instantiation, so the
    interruption would be blamed on the FMU. Held here, it is raised by the
    master once the call has returned. Main thread only (signals go there).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if previous is None else previous)
        if received:
            signal.raise_signal(signal.SIGINT)  # whatever was installed: KeyboardInterrupt by default


@contextmanager
def open_slaves(components: list[Component]) -> Iterator[dict[str, Slave]]:
    """Load and instantiate every component; close all of them on exit."""
    slaves: dict[str, Slave] = {}
    try:
        for comp in components:
            slaves[comp.name] = Slave(comp)
            slaves[comp.name].instantiate()
        yield slaves
    finally:
        for slave in slaves.values():
            slave.close()
