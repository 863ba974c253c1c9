"""Exit soak: the same ``rpo run`` again and again, each in a fresh process, under heap checks.

    .venv/bin/python bench/bench_exit.py [--runs 20] [--checks heap|plain] [-- RUN ARGS...]

The default run is the command line that once aborted at interpreter exit,
after writing its summary ("corrupted double-linked list", exit 134)::

    rpo run --set estimator.latency_s=2.0 --stop-time 10 --no-progress

``--checks heap`` (default) runs each child under ``PYTHONMALLOC=debug``,
``MALLOC_CHECK_=3`` and ``MALLOC_PERTURB_`` with glibc's
``libc_malloc_debug.so.0`` preloaded (glibc 2.34 and later ignore
``MALLOC_CHECK_`` without it), so a double free or a write to freed memory
aborts the child instead of passing by chance; ``plain`` runs the children
as a user does. Core dumps are enabled and kept in the run's folder when a
child dies from a signal (``gdb .venv/bin/python core`` then ``bt``). Prints
one line per run and the exit-status histogram; exits 1 if any run died
from a signal (134, 139, or a negative status). The FMUs are copied first:
``build/fmus/`` may be rebuilt in place by a concurrent ``rpo build``.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rpo.systems.cli import ensure_fmus_built
from rpo.systems.library import SYSTEMS
from rpo.systems.ssp import read_system

DEFAULT_ARGS = ["--set", "estimator.latency_s=2.0", "--stop-time", "10", "--no-progress"]
MALLOC_DEBUG_DIRS = ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/lib64", "/usr/lib64", "/usr/lib")


def heap_checked_env() -> dict[str, str]:
    """The environment of a child whose heap misuse aborts it (CPython's and glibc's checks)."""
    env = dict(os.environ, PYTHONMALLOC="debug", MALLOC_CHECK_="3", MALLOC_PERTURB_="165")
    lib = next((Path(d) / "libc_malloc_debug.so.0" for d in MALLOC_DEBUG_DIRS
                if (Path(d) / "libc_malloc_debug.so.0").exists()), None)
    if lib is not None:
        env["LD_PRELOAD"] = " ".join(filter(None, [str(lib), os.environ.get("LD_PRELOAD")]))
    return env


def _cores_on() -> None:
    resource.setrlimit(resource.RLIMIT_CORE, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))


def one_run(cmd: list[str], folder: Path, env: dict[str, str]) -> tuple[int, float, str]:
    """Run ``cmd`` in ``folder`` (cwd, so a core lands there); (exit status, wall [s], last stderr line)."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd + ["--out", str(folder / "out")], cwd=folder, env=env, capture_output=True,
                          text=True, timeout=900, preexec_fn=_cores_on)
    tail = (proc.stderr.strip().splitlines() or [""])[-1]
    return proc.returncode, time.perf_counter() - t0, tail


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--checks", choices=("heap", "plain"), default="heap")
    parser.add_argument("--system", default="proximity")
    parser.add_argument("run_args", nargs="*", help="arguments of rpo run (after --)")
    args = parser.parse_args(argv)
    structure = read_system(SYSTEMS / f"{args.system}.ssd")
    ensure_fmus_built(structure)
    work = Path(tempfile.mkdtemp(prefix="rpo-bench-exit-"))
    fmus = work / "fmus"
    fmus.mkdir()
    for comp in structure.components:
        shutil.copy2(comp.fmu, fmus)
    cmd = [sys.executable, "-m", "rpo.systems.cli", "run", args.system, "--fmu-dir", str(fmus),
           *(args.run_args or DEFAULT_ARGS)]
    env = heap_checked_env() if args.checks == "heap" else dict(os.environ)
    print(" ".join(cmd), f"[{args.checks}]", flush=True)
    codes: collections.Counter[int] = collections.Counter()
    for i in range(args.runs):
        folder = work / f"run{i}"
        folder.mkdir()
        rc, wall, tail = one_run(cmd, folder, env)
        codes[rc] += 1
        print(f"run {i:3d}: exit {rc:4d}  {wall:6.1f} s  {tail[:100] if rc else ''}", flush=True)
        if rc in (0, 2):
            shutil.rmtree(folder)  # keep only the folders (and cores) of runs that died
    died = sum(n for rc, n in codes.items() if rc < 0 or rc >= 128)
    print(f"exit statuses: {dict(sorted(codes.items()))}; died from a signal: {died} of {args.runs}; kept: {work}")
    if not died:
        shutil.rmtree(work)
    return 1 if died else 0


if __name__ == "__main__":
    sys.exit(main())
