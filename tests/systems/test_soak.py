"""Soak: every FMU instantiated, stepped and freed many times in one process.

Campaign workers reuse their process for run after run. Each cycle is what
one run does with one FMU: extract, instantiate, set the system's parameters,
initialise, step once, terminate, free. The resident set must stay flat and
nothing may crash (.ci/run repeats it under ``PYTHONMALLOC=debug`` and
``MALLOC_CHECK_=3``).

The suite runs 20 cycles per FMU; ``RPO_SOAK_CYCLES=200`` (the CI step) runs
the issue's 200.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import sys

from pathlib import Path

import pytest

from rpo.systems.master.slaves import Slave

pytestmark = pytest.mark.fmu

CYCLES = int(os.environ.get("RPO_SOAK_CYCLES", "20"))
WARM_UP = 2  # the first instantiation imports numpy, scipy, OpenCV, numba kernels...
RSS_GROWTH_MAX_MB = 50.0


def _rss_mb() -> float:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def _cycle(component, step: float) -> None:
    slave = Slave(component)
    try:
        slave.instantiate()
        slave.setup(0.0)
        slave.enter_initialization()
        slave.exit_initialization()
        slave.do_step(0.0, step)
    finally:
        slave.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
def test_instantiate_step_free_cycles_keep_memory_flat(shipped, tmp_path):
    structure = shipped("proximity")  # all four FMUs, with the closed loop's parameters
    # private copies: build/fmus/ may be rebuilt by another process while this runs
    components = [dataclasses.replace(c, fmu=Path(shutil.copy2(c.fmu, tmp_path))) for c in structure.components]
    for component in components:
        step = component.step or structure.base_step
        for _ in range(WARM_UP):
            _cycle(component, step)
    path_before, rss_before = list(sys.path), _rss_mb()
    for component in components:
        step = component.step or structure.base_step
        for _ in range(CYCLES):
            _cycle(component, step)
    growth = _rss_mb() - rss_before
    assert growth < RSS_GROWTH_MAX_MB, f"RSS grew {growth:.1f} MB over {CYCLES} cycles of each FMU"
    assert sys.path == path_before  # pythonfmu's resources folders taken out again
