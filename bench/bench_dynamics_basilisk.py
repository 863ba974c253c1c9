"""Dynamics through ``rpo run`` against Basilisk on the same steps, in one process.

    .venv/bin/python bench/bench_dynamics_basilisk.py [--stop 1200] [--repeat 3]

The scenario is ``free_drift`` for 1200 s at 0.1 s (12 000 steps): two spacecraft
in a 500 km circular orbit, point mass + J2, RK4. It runs three ways:

1. Basilisk (PyPI ``bsk``, the ``[bench]`` extra): two ``spacecraft.Spacecraft``
   hubs under one Earth with J2 (normalised ``C20 = -J2/sqrt(5)``, set directly,
   no support-data download), the default RK4 integrator, each state recorded
   every 10 s. Timed: ``ExecuteSimulation`` only (start-up excluded).
2. rpo: ``free_drift`` through ``simulate_system``, every output recorded every
   10 s to a CSV file. Timed from the first sample (after instantiation and
   initialisation) to the end of the run: start-up excluded, as for Basilisk.
3. The rpo dynamics block called directly in Python (no FMI, no master).

Prints the median of ``--repeat`` runs and the ratios to Basilisk (issue 13,
target: rpo through the master <= 1.5x Basilisk). Without ``bsk`` installed
the Basilisk part is skipped with a message and the rpo times still print.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from rpo.blocks.constants import J2, MU, R_E
from rpo.blocks.dynamics import DynamicsBlock
from rpo.fmus.build import FMU_DIR, build_fmu
from rpo.systems.library import SYSTEMS
from rpo.systems.master.observers import Observer
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.ssp import read_system

H = 0.1
ALTITUDE = 500e3


def basilisk(stop: float) -> float | None:
    """Seconds Basilisk takes for the run (ExecuteSimulation only); None without bsk."""
    try:
        from Basilisk.simulation import gravityEffector, spacecraft
        from Basilisk.utilities import SimulationBaseClass, macros, simIncludeGravBody
    except ImportError:
        return None
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("dynamics").addTask(sim.CreateNewTask("step", macros.sec2nano(H)))
    factory = simIncludeGravBody.gravBodyFactory()
    earth = factory.createEarth()
    earth.isCentralBody = True
    harmonics = gravityEffector.SphericalHarmonicsGravityModel()
    harmonics.muBody, harmonics.radEquator, harmonics.maxDeg = MU, R_E, 2
    harmonics.cBar = [[1.0], [0.0, 0.0], [-J2 / math.sqrt(5.0), 0.0, 0.0]]
    harmonics.sBar = [[0.0], [0.0, 0.0], [0.0, 0.0, 0.0]]
    earth.gravityModel = harmonics
    a = R_E + ALTITUDE
    v = math.sqrt(MU / a)
    for name, along in (("target", 0.0), ("chaser", 18.0)):
        sc = spacecraft.Spacecraft()
        sc.ModelTag = name
        sc.hub.mHub = 3.59
        sc.hub.IHubPntBc_B = np.diag([0.02, 0.02, 0.02]).tolist()
        sc.hub.r_CN_NInit = [[a], [along], [0.0]]
        sc.hub.v_CN_NInit = [[0.0], [v], [0.0]]
        sc.hub.omega_BN_BInit = [[0.01], [0.0], [-0.02]]
        factory.addBodiesTo(sc)
        sim.AddModelToTask("step", sc)
        sim.AddModelToTask("step", sc.scStateOutMsg.recorder(macros.sec2nano(10.0)))
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(stop))
    t0 = time.perf_counter()
    sim.ExecuteSimulation()
    return time.perf_counter() - t0


class _LoopClock(Observer):
    """Wall time from the first sample (FMUs initialised) to the end of the run."""

    def on_sample(self, t, row):
        if not hasattr(self, "start"):
            self.start = time.perf_counter()

    def on_finish(self, ok, message=""):
        self.end = time.perf_counter()


def through_rpo(stop: float, fmu: Path, out: Path) -> float:
    """Seconds of the ``free_drift`` loop through the master, start-up excluded."""
    structure = read_system(SYSTEMS / "free_drift.ssd")
    for component in structure.components:  # the dynamics FMU of this very checkout
        component.fmu = fmu
    clock = _LoopClock()
    simulate_system(structure, RunOptions(stop_time=stop, output_interval=10.0, out_dir=out, observers=[clock]))
    return clock.end - clock.start


def direct(stop: float) -> float:
    """Seconds of the dynamics block stepped in Python, inputs held at zero."""
    block = DynamicsBlock({})
    u = {"F_C": np.zeros(3), "T_C": np.zeros(3)}
    block.initialize(0.0, u)
    t0 = time.perf_counter()
    for n in range(int(round(stop / H))):
        block.step(n * H, H, u)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=1200.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", Path(tmp))
        through_rpo(10.0, fmu, Path(tmp) / "warm")  # imports and caches outside the timing
        rpo = statistics.median(through_rpo(args.stop, fmu, Path(tmp) / f"run{i}") for i in range(args.repeat))
    block = statistics.median(direct(args.stop) for _ in range(args.repeat))
    runs = [basilisk(args.stop) for _ in range(args.repeat)]
    steps = int(round(args.stop / H))
    print(f"free_drift: {args.stop:.0f} s at {H} s ({steps} steps), two spacecraft, J2, RK4; "
          f"median of {args.repeat}, start-up excluded")
    print(f"rpo through the master (every 10 s to CSV): {rpo:6.3f} s  {1e6 * rpo / steps:6.1f} us/step")
    print(f"rpo dynamics block, direct               : {block:6.3f} s  {1e6 * block / steps:6.1f} us/step")
    if None in runs:
        print("Basilisk: skipped (not installed: pip install -e '.[bench]' or pip install bsk)")
        return
    bsk = statistics.median(runs)
    print(f"Basilisk (ExecuteSimulation)             : {bsk:6.3f} s  {1e6 * bsk / steps:6.1f} us/step")
    print(f"ratio rpo run / Basilisk: {rpo / bsk:5.2f}x (target <= 1.5x); block / Basilisk: {block / bsk:5.2f}x")


if __name__ == "__main__":
    main()
