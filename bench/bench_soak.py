"""Soak: instantiate/step/free cycles of each FMU in one process, as a campaign worker does.

    .venv/bin/python bench/bench_soak.py [--cycles 200] [--system proximity]

For each component of the system: two warm-up cycles (the first one imports
numpy, scipy, OpenCV...), then ``--cycles`` cycles of extract, instantiate,
set parameters, initialise, one step, terminate, free. Prints the time per
cycle and the resident memory (RSS) before and after, per FMU and in all.
``tests/systems/test_soak.py`` asserts the same loop (growth < 50 MB).
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import tempfile
import time
from pathlib import Path

from rpo.systems.cli import ensure_fmus_built
from rpo.systems.library import SYSTEMS
from rpo.systems.master.slaves import Slave
from rpo.systems.ssp import read_system


def rss_mb() -> float:
    """The process's resident set [MB], from /proc/self/status."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def cycle(component, step: float) -> None:
    """One run's worth of life cycle for one FMU."""
    slave = Slave(component)
    try:
        slave.instantiate()
        slave.setup(0.0)
        slave.enter_initialization()
        slave.exit_initialization()
        slave.do_step(0.0, step)
    finally:
        slave.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=200)
    parser.add_argument("--system", default="proximity")
    args = parser.parse_args()
    structure = read_system(SYSTEMS / f"{args.system}.ssd")
    ensure_fmus_built(structure)
    private = Path(tempfile.mkdtemp(prefix="rpo-soak-"))  # build/fmus/ may be rebuilt meanwhile
    components = [dataclasses.replace(c, fmu=Path(shutil.copy2(c.fmu, private))) for c in structure.components]
    try:
        run(structure, components, args.cycles)
    finally:
        shutil.rmtree(private, ignore_errors=True)


def run(structure, components, cycles: int) -> None:
    """Warm up, then cycle each component and print the table."""
    for component in components:
        for _ in range(2):
            cycle(component, component.step or structure.base_step)
    start, path_len = rss_mb(), len(sys.path)
    print(f"{'component':<12} {'ms/cycle':>9} {'RSS before':>11} {'RSS after':>10} {'growth':>8}")
    for component in components:
        step = component.step or structure.base_step
        before, t0 = rss_mb(), time.perf_counter()
        for _ in range(cycles):
            cycle(component, step)
        ms = (time.perf_counter() - t0) / cycles * 1e3
        after = rss_mb()
        print(f"{component.name:<12} {ms:9.1f} {before:9.1f} MB {after:8.1f} MB {after - before:+6.1f} MB")
    print(f"all: {cycles} cycles x {len(components)} FMUs, RSS {start:.1f} -> {rss_mb():.1f} MB "
          f"({rss_mb() - start:+.1f} MB); sys.path {path_len} -> {len(sys.path)} entries")


if __name__ == "__main__":
    main()
