"""FMI overhead of the master: the dynamics FMU through ``simulate_system``
versus the same block called directly in Python, same scenario.

    .venv/bin/python bench/bench_master_overhead.py [--stop 1200] [--repeat 3]

Prints wall time, µs per dynamics step and the ratio (target: FMI overhead
≤ 1.3×; 1200 s at 0.1 s in under 2 s), split into the floor that FMPy and
pythonfmu set (the same FMU stepped by a bare FMPy loop) and what the master
adds. FMU start-up (extract, instantiate) is counted in the master's time, as
a user sees it.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from rpo.blocks.dynamics.block import DynamicsBlock
from rpo.fmus.build import FMU_DIR, build_fmu
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure

H = 0.1


def direct(stop: float) -> float:
    block = DynamicsBlock({})
    u = {"F_C": np.zeros(3), "T_C": np.zeros(3)}
    t0 = time.perf_counter()
    block.initialize(0.0, u)
    for n in range(int(round(stop / H))):
        block.step(n * H, H, u)
    return time.perf_counter() - t0


def raw_fmpy(fmu: Path, stop: float) -> float:
    """The floor: the same FMU stepped by a bare FMPy loop (no master, no transfers)."""
    md = read_model_description(str(fmu))
    folder = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="raw")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        t0 = time.perf_counter()
        for n in range(int(round(stop / H))):
            slave.doStep(n * H, H)
        elapsed = time.perf_counter() - t0
        slave.terminate()
    finally:
        slave.freeInstance()
    return elapsed


def through_master(fmu: Path, stop: float) -> float:
    s = SystemStructure("bench", base_step=H)
    s.add("dynamics", fmu, H)
    t0 = time.perf_counter()
    simulate_system(s, RunOptions(stop_time=stop, output_interval=1.0))
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=1200.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", Path(tmp))
        through_master(fmu, 10.0)  # warm caches (imports, numba) outside the timing
        steps = int(round(args.stop / H))
        d = [direct(args.stop) for _ in range(args.repeat)]
        f = [raw_fmpy(fmu, args.stop) for _ in range(args.repeat)]
        m = [through_master(fmu, args.stop) for _ in range(args.repeat)]
    d_med, f_med, m_med = statistics.median(d), statistics.median(f), statistics.median(m)
    print(f"scenario: {args.stop:.0f} s at {H} s steps ({steps} steps), median of {args.repeat}")
    print(f"direct block  : {d_med:7.3f} s  {1e6 * d_med / steps:7.1f} us/step")
    print(f"bare FMPy loop: {f_med:7.3f} s  {1e6 * f_med / steps:7.1f} us/step  (FMPy + pythonfmu floor)")
    print(f"master + FMU  : {m_med:7.3f} s  {1e6 * m_med / steps:7.1f} us/step  (incl. start-up)")
    print(f"FMI overhead  : {m_med / d_med:7.2f} x   (target <= 1.3x; 1200 s in < 2 s)")
    print(f"  of which FMPy + pythonfmu {f_med / d_med:.2f} x, the master {m_med / f_med:.2f} x")


if __name__ == "__main__":
    main()
