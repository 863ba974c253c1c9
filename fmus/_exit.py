"""Release each FMU library's pythonfmu state before a Python host exits.

pythonfmu 0.7's binary keeps a static ``std::shared_ptr<PyState>``, made by
the first ``fmi2Instantiate``. A library still loaded when the process exits
releases it twice: ``exit`` runs the C++ static destructor, then the loader's
``_dl_fini`` runs the library's ``onLibraryUnload``, which resets the
destroyed pointer again (valgrind: an invalid read in
``finalizePythonInterpreter`` from ``_dl_fini``). Whether glibc then aborts
("corrupted double-linked list", exit 134) depends on what the freed memory
holds: about one process in four after a closed-loop run. ``dlclose`` does not
unload the first FMU library of a process (the later ones bind its C++ unique
symbols), so any Python host that ran an rpo FMU, FMPy's ``simulate_fmu``
among them, ends with one such library.

The rpo master resets the state itself when it frees an instance
(:func:`rpo.systems.master.slaves.end_pythonfmu_state`). For every other
Python host the FMU does it: at instantiation it notes its library's
``finalizePythonInterpreter``, and an ``atexit`` handler (run by
``Py_FinalizeEx``, before ``exit``) calls it for each library still mapped.
The exit-time reset then finds the pointer empty.

Only where the host is a Python process: in a C host, pythonfmu's own thread
started the interpreter and finalises it from inside that very reset, so
there is nothing to do before it. Linux only (``/proc/self/maps``, ``.so``).
"""

from __future__ import annotations

import atexit
import ctypes
import os
import sys
from pathlib import Path

# library path (as the kernel maps it) -> address of its finalizePythonInterpreter
_FINALIZERS: dict[str, int] = {}


def release_state_at_exit(model_identifier: str, resources: str | None) -> None:
    """Note this FMU library's state release, to run when the interpreter exits.

    Called from each instantiation; a library is noted once. Does nothing
    where it cannot tell the library (no resources folder, not Linux) or the
    host is not a Python process.
    """
    if not sys.platform.startswith("linux") or not resources or not _python_host():
        return
    library = str(Path(resources).resolve().parent / "binaries" / "linux64" / f"{model_identifier}.so")
    if library in _FINALIZERS:
        return
    try:
        # the host has it loaded: RTLD_NOLOAD only finds it (matched by file), one reference
        # taken here and given back at once, so the host's dlclose still unloads it
        handle = ctypes.CDLL(library, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
    except OSError:
        return  # not loaded under this name (a host that copied the binary elsewhere)
    try:
        address = ctypes.cast(handle.finalizePythonInterpreter, ctypes.c_void_p).value
    except AttributeError:
        address = None  # not a pythonfmu binary
    finally:
        import _ctypes
        _ctypes.dlclose(handle._handle)
    if address is None:
        return
    if not _FINALIZERS:
        atexit.register(_release_all)
    _FINALIZERS[library] = address


def _python_host() -> bool:
    # a C host's interpreter is started by pythonfmu's Py_Initialize, without a command line
    return bool(getattr(sys, "orig_argv", sys.argv and sys.argv[0]))


def _release_all() -> None:
    """Reset the state of every noted library still mapped at its noted address."""
    mapped = _mapped_ranges()
    for library, address in _FINALIZERS.items():
        if any(start <= address < end for start, end in mapped.get(library, ())):
            ctypes.CFUNCTYPE(None)(address)()
    _FINALIZERS.clear()


def _mapped_ranges() -> dict[str, list[tuple[int, int]]]:
    """Mapped file -> its address ranges (a deleted file keeps its name, marked ``(deleted)``)."""
    ranges: dict[str, list[tuple[int, int]]] = {}
    with open("/proc/self/maps") as maps:
        for line in maps:
            fields = line.split(None, 5)
            if len(fields) < 6:
                continue
            path = fields[5].rstrip("\n").removesuffix(" (deleted)")
            start, end = (int(a, 16) for a in fields[0].split("-"))
            ranges.setdefault(path, []).append((start, end))
    return ranges
