"""Start-up of the FMU scripts, with and without the deferred filterpy subpackages.

Each sample is a fresh interpreter that imports the four FMU scripts
(dynamics, camera, estimator, controller) and prints its process CPU time.
"before" first imports ``scipy.stats`` and ``filterpy.kalman`` the plain way,
which is what the estimator did before ``rpo.blocks.estimator._filterpy``
(filterpy's package ``__init__`` imported ``scipy.stats`` and
``scipy.ndimage``); "after" imports only the scripts. The two alternate, and
the best of N of each is printed with the ratio.

    python bench/bench_estimator_startup.py [N]
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

FMU_DIR = Path(__file__).resolve().parent.parent / "fmus"
SCRIPTS = ("rpo_dynamics_fmu", "rpo_camera_fmu", "rpo_estimator_fmu", "rpo_controller_fmu")
PROBE = """
import importlib.util, sys, time
{pre}
for name in {scripts!r}:
    spec = importlib.util.spec_from_file_location(name, {fmu_dir!r} + "/" + name + ".py")
    spec.loader.exec_module(importlib.util.module_from_spec(spec))
print(time.process_time(), "scipy.stats" in sys.modules)
"""


def sample(pre: str) -> tuple[float, bool]:
    """Process CPU [s] of a fresh interpreter importing the scripts, and whether scipy.stats got loaded."""
    code = PROBE.format(pre=pre, scripts=SCRIPTS, fmu_dir=str(FMU_DIR))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    cpu, stats = out.stdout.split()
    return float(cpu), stats == "True"


def main(argv: list[str]) -> None:
    n = int(argv[1]) if len(argv) > 1 else 5
    runs: dict[str, list[float]] = {"before": [], "after": []}
    stats = {}
    for _ in range(n):
        for label, pre in (("before", "import scipy.stats, filterpy.kalman"), ("after", "")):
            cpu, stats[label] = sample(pre)
            runs[label].append(cpu)
    for label, cpu in runs.items():
        print(f"{label:6s} best {min(cpu):.3f} s CPU, all {' '.join(f'{c:.3f}' for c in cpu)} "
              f"(scipy.stats loaded: {stats[label]})")
    print(f"after / before: {min(runs['after']) / min(runs['before']):.2f}")


if __name__ == "__main__":
    main(sys.argv)
