"""Build the example sun sensor FMU, wire it to the dynamics FMU and run it.

    python examples/new_block/rpo_example_sunsensor_system.py [--out DIR] [--sigma RAD]

The chaser spins about Z_C at :data:`SPIN_RATE` with the Sun starting on
the sensor's boresight (+Y_C): the Sun leaves the 45 deg field of view after
about 5.2 s, so a 10 s run shows the sensor seeing it and losing it. Prints
the fraction of samples with the Sun seen and the largest angle between the
reading and the dynamics' true ``sun_C``. docs/new-block.md walks through it.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from rpo.fmus.build import FMU_DIR, build_fmu
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure

HERE = Path(__file__).resolve().parent
SPIN_RATE = 0.15  # rad/s about Z_C: 45 deg / 0.15 rad/s = 5.2 s in view
FOV_HALF_ANGLE = math.radians(45.0)
RECORD = ["dynamics.sun_C", "dynamics.q_CI", "dynamics.q_HI", "sunsensor.sun_meas_C", "sunsensor.sun_valid"]


def build(out_dir: str | Path) -> dict[str, Path]:
    """Build the dynamics and sun sensor FMUs into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Folder for the ``.fmu`` files (created if missing).

    Returns
    -------
    dict
        ``{"dynamics": path, "sunsensor": path}``.
    """
    return {
        "dynamics": build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", out_dir),
        # the block module lives beside the script, outside rpo: bundle it explicitly
        "sunsensor": build_fmu(HERE / "rpo_sunsensor_fmu.py", out_dir,
                               extra_files=[HERE / "rpo_example_sunsensor.py"]),
    }


def sun_sensor_system(fmus: dict[str, Path], sigma: float = 0.0, stop_time: float = 10.0) -> SystemStructure:
    """The dynamics feeding the sun sensor, both at 0.1 s.

    Parameters
    ----------
    fmus : dict
        FMU paths, as :func:`build` returns them.
    sigma : float
        Sensor angular noise per axis [rad].
    stop_time : float
        Default end of the run [s].

    Returns
    -------
    SystemStructure
    """
    s = SystemStructure("sun_sensor", base_step=0.1, stop_time=stop_time)
    s.add("dynamics", fmus["dynamics"], 0.1)
    s.set("dynamics.omega_IC_C0[3]", SPIN_RATE)  # torque-free spin about the major axis: constant rate
    s.add("sunsensor", fmus["sunsensor"], 0.1, fov_half_angle=FOV_HALF_ANGLE, sigma=sigma)
    s.connect("dynamics.sun_C", "sunsensor.sun_C")  # a vector name connects every element
    return s


def columns(samples: np.ndarray, name: str, size: int) -> np.ndarray:
    """The ``(n, size)`` array of a recorded vector.

    Parameters
    ----------
    samples : structured ndarray
        ``RunResult.samples``: one field per recorded scalar (``"comp.var[i]"``).
    name : str
        The vector's base name, ``"comp.var"``.
    size : int
        Number of elements.

    Returns
    -------
    (n, size) ndarray
    """
    return np.column_stack([samples[f"{name}[{i}]"] for i in range(1, size + 1)])


def main(argv: list[str] | None = None) -> int:
    """Build, run 10 s and print what the sensor saw."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="folder for the FMUs (default: a temporary one)")
    ap.add_argument("--sigma", type=float, default=0.01, help="sensor noise per axis [rad]")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        fmus = build(args.out or tmp)
        samples = simulate_system(sun_sensor_system(fmus, sigma=args.sigma), RunOptions(record=RECORD)).samples
    valid = samples["sunsensor.sun_valid"] > 0.5
    meas, true = columns(samples, "sunsensor.sun_meas_C", 3), columns(samples, "dynamics.sun_C", 3)
    error = np.degrees(np.arccos(np.clip(np.sum(meas * true, axis=1), -1.0, 1.0)))[valid]
    print(f"{len(samples)} samples, Sun seen in {valid.mean():.0%} (until t = {samples['time'][valid][-1]:.1f} s), "
          f"largest error {error.max():.2f} deg (sigma {math.degrees(args.sigma):.2f} deg per axis)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
