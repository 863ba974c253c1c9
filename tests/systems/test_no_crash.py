"""No crash, and the right component blamed (issue 10).

The heap tests run a child under ``PYTHONMALLOC=debug`` and ``MALLOC_CHECK_=3``:
before the fix, a Python exception inside an FMU call freed the pythonfmu
instance twice and the child died at exit (segfault or glibc abort) after
printing a clean error. ``MALLOC_CHECK_`` works only with glibc's
``libc_malloc_debug.so.0`` preloaded (glibc 2.34 and later ignore it otherwise),
so the children preload it where it is installed.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap

import pytest

import rpo
from rpo.systems.errors import FmuStepError

pytestmark = pytest.mark.fmu

# ten cycles: without the fix the child died in 10 of 10 runs with 10 cycles (plain malloc)
CHILD = textwrap.dedent('''
    import sys
    from pathlib import Path
    if sys.argv[2] == "unguarded":  # as a third-party pythonfmu FMU: exceptions reach the C wrapper
        import rpo.fmus._guard
        rpo.fmus._guard.ENTRY_POINTS.clear()
    from rpo.systems.errors import FmuStepError
    from rpo.systems.master.slaves import Slave
    from rpo.systems.structure import Component
    for _ in range(10):
        s = Slave(Component(name="controller", fmu=Path(sys.argv[1])))
        try:
            s.instantiate(); s.setup(0.0); s.enter_initialization(); s.exit_initialization()
            # pythonfmu's get_real raises TypeError for a value reference that is not a Real
            vr = next(v.valueReference for v in s.variables.values() if v.type != "Real")
            s.get_typed("Real", [vr])
        except FmuStepError as exc:
            print(exc.status)
        finally:
            s.close()
''')


# glibc's malloc debugging library: without it MALLOC_CHECK_ does nothing (glibc >= 2.34)
MALLOC_DEBUG = next((p for p in ("/lib/x86_64-linux-gnu/libc_malloc_debug.so.0", "/usr/lib64/libc_malloc_debug.so.0",
                                 "/lib64/libc_malloc_debug.so.0", "/usr/lib/libc_malloc_debug.so.0")
                     if os.path.exists(p)), None)


def heap_checked_env() -> dict[str, str]:
    """The environment of a child whose heap misuse aborts it: CPython's and glibc's checks."""
    env = dict(os.environ, PYTHONMALLOC="debug", MALLOC_CHECK_="3", MALLOC_PERTURB_="165")
    if MALLOC_DEBUG:
        env["LD_PRELOAD"] = " ".join(filter(None, [MALLOC_DEBUG, os.environ.get("LD_PRELOAD")]))
    return env


def _child(*args: str, code: str = CHILD) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300,
                          env=heap_checked_env())


def test_an_exception_inside_an_rpo_fmu_is_an_error_not_a_heap_corruption(shipped):
    fmu = shipped("truth_loop").component("controller").fmu
    proc = _child(str(fmu), "guarded")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["error"] * 10  # logged by the guard, read from the log by the master


def test_the_master_calls_nothing_on_an_instance_after_fmi2_fatal(shipped):
    fmu = shipped("truth_loop").component("controller").fmu
    proc = _child(str(fmu), "unguarded")
    assert proc.returncode == 0, proc.stderr[-2000:]  # was a segfault: terminate/free after the wrapper freed it
    assert proc.stdout.split() == ["fatal"] * 10


def test_a_blown_up_state_is_blamed_on_the_dynamics_when_it_happens(shipped, tmp_path):
    shipped("proximity")
    with pytest.raises(FmuStepError) as err:
        rpo.run("proximity", stop_time=6.0, out=tmp_path, progress=False, set={"dynamics.v_TC_H0": [1e300, 0.0, 0.0]})
    # not the camera at t = 5 s, which was the first to read the NaN
    assert err.value.component == "dynamics" and err.value.t == 0.0
    assert "output r_TC_H not finite at t=0.1 s" in str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_a_blown_up_open_system_fails_instead_of_writing_nan(shipped, tmp_path):
    shipped("free_drift")
    with pytest.raises(FmuStepError, match=r"^dynamics at t=0 s: fmi2DoStep returned discard: .*not finite at t=0\.1 s"):
        rpo.run("free_drift", stop_time=1.0, out=tmp_path, progress=False, set={"dynamics.v_TC_H0": [1e300, 0, 0]})


SIGINT_CHILD = textwrap.dedent('''
    import os, shutil, signal, sys
    from pathlib import Path
    from rpo.errors import RpoError
    from rpo.systems.library import SYSTEMS
    from rpo.systems.master.options import RunOptions
    from rpo.systems.master.run import simulate_system
    from rpo.systems.ssp import read_system

    structure = read_system(SYSTEMS / "free_drift.ssd")
    for comp in structure.components:  # a private copy: build/fmus/ may be rebuilt meanwhile
        comp.fmu = Path(shutil.copy2(comp.fmu, sys.argv[1]))

    def hook(event, args):
        # a real Ctrl-C, delivered while fmi2Instantiate imports the FMU's script: the
        # Python code pythonfmu runs gets the KeyboardInterrupt and the FMU reports a failure
        if event == "import" and args[0] == "rpo_dynamics_fmu":
            os.kill(os.getpid(), signal.SIGINT)
    sys.addaudithook(hook)
    try:
        simulate_system(structure, RunOptions(stop_time=1.0))
    except KeyboardInterrupt as exc:
        print("interrupted:", exc)
    except RpoError as exc:
        print("blamed:", exc)
''')


def test_ctrl_c_during_start_up_is_an_interruption_not_an_fmu_error(shipped, tmp_path):
    shipped("free_drift")
    # SIGINT at its default in the child even when this suite runs as a background job (inherited SIG_IGN)
    proc = subprocess.run([sys.executable, "-c", SIGINT_CHILD, str(tmp_path)], capture_output=True, text=True,
                          timeout=300, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # held over the call and raised by the master: not "fmi2Instantiate returned error: ... unknown error"
    assert proc.stdout.strip() == "interrupted:", proc.stdout + proc.stderr


# Slave.close's own calls: a third-party pythonfmu FMU whose terminate raises answers fmi2Fatal there
CLOSE_CHILD = textwrap.dedent('''
    import sys
    from pathlib import Path
    import rpo.fmus._guard
    rpo.fmus._guard.ENTRY_POINTS.clear()  # unguarded, as a third-party pythonfmu FMU
    from rpo.fmus._expose import BlockFmu
    from rpo.systems.master.slaves import Slave
    from rpo.systems.structure import Component

    def terminate(self):
        raise RuntimeError("terminate failed")

    def init(self, _init=BlockFmu.__init__, **kwargs):
        _init(self, **kwargs)
        self.log("queued by __init__")  # pythonfmu delivers it at the instance's next call

    if sys.argv[2] == "terminate":
        BlockFmu.terminate = terminate
    else:
        BlockFmu.__init__ = init
    for _ in range(5):
        s = Slave(Component(name="controller", fmu=Path(sys.argv[1])))
        s.instantiate()
        if sys.argv[2] == "terminate":
            s.setup(0.0); s.enter_initialization(); s.exit_initialization(); s.do_step(0.0, 0.1)
        s.close()
        print(s._fatal, s.log[-1].split(chr(10))[0])
''')


def test_a_fatal_answer_while_closing_stops_the_calls_there(shipped, tmp_path):
    fmu = shutil.copy2(shipped("truth_loop").component("controller").fmu, tmp_path)  # build/fmus may be rebuilt
    proc = _child(str(fmu), "terminate", code=CLOSE_CHILD)
    # was a segfault (SIGSEGV under these checks; often none in plain runs): fmi2FreeInstance after a fatal terminate
    assert proc.returncode == 0, proc.stderr[-2000:]
    fatal = "True [fatal] Fatal py exception encountered: [terminate] PyObject_CallMethod"
    assert proc.stdout.splitlines() == [fatal] * 5


def test_messages_still_queued_are_delivered_before_fmi2_free_instance(shipped, tmp_path):
    fmu = shutil.copy2(shipped("truth_loop").component("controller").fmu, tmp_path)
    proc = _child(str(fmu), "init-log", code=CLOSE_CHILD)
    # was a segfault in every run: pythonfmu's destructor sent the message through the logger it had freed
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines() == ["False [ok] queued by __init__"] * 5


@pytest.mark.parametrize("run", range(2))
def test_the_closed_loop_with_a_latency_ends_without_a_signal(shipped, tmp_path, run):
    # the command line that once aborted at exit ("corrupted double-linked list", rc 134) after its summary
    structure = shipped("proximity")
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    for comp in structure.components:
        shutil.copy2(comp.fmu, fmus)
    cmd = [sys.executable, "-m", "rpo.systems.cli", "run", "--fmu-dir", str(fmus), "--set", "estimator.latency_s=2.0",
           "--stop-time", "10", "--no-progress", "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=heap_checked_env())
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "out" / "summary.json").is_file()


# After a run, which FMU libraries are still loaded, and does each still hold pythonfmu's static
# std::shared_ptr<PyState>? Read from memory at the symbol's offset (the library is not stripped).
STATE_CHILD = textwrap.dedent('''
    import ctypes, struct, sys, tempfile, zipfile
    from pathlib import Path
    import rpo
    import rpo.fmus._guard
    if sys.argv[1] == "fatal":
        rpo.fmus._guard.ENTRY_POINTS.clear()  # unguarded: pythonfmu's get_real raises into the wrapper

    def symbol(data, name):
        """st_value of a .symtab symbol of a 64-bit little-endian ELF image."""
        shoff, = struct.unpack_from("<Q", data, 0x28)
        shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
        sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
        for _, kind, _, _, offset, size, link, _, _, entsize in sections:
            if kind == 2:  # SHT_SYMTAB
                strings = sections[link][4]
                for k in range(size // entsize):
                    name_at, _, _, _, value, _ = struct.unpack_from("<IBBHQQ", data, offset + k * entsize)
                    if data[strings + name_at:data.index(b"\\0", strings + name_at)] == name:
                        return value
        raise LookupError(name)

    def live_states(offset):
        bases = {}
        for line in open("/proc/self/maps"):
            fields = line.split(None, 5)
            if len(fields) == 6 and "/binaries/linux64/Rpo" in fields[5] and int(fields[2], 16) == 0:
                bases.setdefault(fields[5].strip(), int(fields[0].split("-")[0], 16))
        return {path: ctypes.string_at(base + offset, 16) != bytes(16) for path, base in bases.items()}

    structure = rpo.load_system("proximity")
    with zipfile.ZipFile(structure.component("controller").fmu) as fmu:
        binary = next(n for n in fmu.namelist() if n.startswith("binaries/linux64/"))
        offset = symbol(fmu.read(binary), b"_ZN12_GLOBAL__N_17pyStateE")
    if sys.argv[1] == "run":
        with tempfile.TemporaryDirectory() as out:
            rpo.run(structure, stop_time=2.0, out=out, progress=False)
    elif sys.argv[1] == "fmpy":  # another Python host: FMPy's own simulate_fmu, no rpo master
        import atexit
        from fmpy import simulate_fmu
        # registered first, so it runs last: after the FMU's own exit handler (rpo.fmus._exit)
        atexit.register(lambda: print(sorted((Path(p).name, live) for p, live in live_states(offset).items())))
        simulate_fmu(str(structure.component("controller").fmu), stop_time=1.0, step_size=0.1, output_interval=0.1)
        raise SystemExit
    else:  # an instance that answered fmi2Fatal stays allocated, and so does its library
        from rpo.systems.errors import FmuStepError
        from rpo.systems.master.slaves import Slave
        slave = Slave(structure.component("controller"))
        slave.instantiate(); slave.setup(0.0); slave.enter_initialization(); slave.exit_initialization()
        try:
            slave.get_typed("Real", [next(v.valueReference for v in slave.variables.values() if v.type != "Real")])
        except FmuStepError as exc:
            print(exc.status)
        slave.close()
    print(sorted((Path(p).name, live) for p, live in live_states(offset).items()))
''')


def test_no_fmu_library_still_loaded_holds_pythonfmu_state_at_exit(shipped, tmp_path):
    # The abort at exit after a successful closed-loop run ("corrupted double-linked list", 1 run in 4):
    # a pythonfmu library still loaded at exit resets its static shared_ptr<PyState> after exit() has run
    # its destructor (valgrind: invalid read in finalizePythonInterpreter from _dl_fini, of a block freed by
    # __run_exit_handlers), a second release of freed memory. The first FMU library (the camera's) stays
    # loaded after dlclose (the later FMU libraries bind its C++ unique symbols), a fatal instance's too.
    shipped("proximity")
    run = subprocess.run([sys.executable, "-c", STATE_CHILD, "run"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    # (library, holds a PyState): loaded, and its state released (was True)
    assert run.stdout.splitlines()[-1] == "[('RpoCamera.so (deleted)', False)]"
    fatal = subprocess.run([sys.executable, "-c", STATE_CHILD, "fatal"], capture_output=True, text=True, timeout=300)
    assert fatal.returncode == 0, fatal.stderr[-2000:]
    assert fatal.stdout.splitlines()[-2:] == ["fatal", "[('RpoController.so (deleted)', False)]"]


def test_an_fmu_run_by_fmpy_alone_releases_its_pythonfmu_state_before_exit(shipped):
    # the same double release at exit for any Python host that ran an rpo FMU without the rpo master
    # (valgrind showed it after one fmpy.simulate_fmu): the FMU's atexit handler resets the state first
    shipped("proximity")
    run = subprocess.run([sys.executable, "-c", STATE_CHILD, "fmpy"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.splitlines()[-1] == "[('RpoController.so (deleted)', False)]"  # loaded, released
