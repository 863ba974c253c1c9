"""The master's and the FMU wrapper's per-step cost: this tree against a git revision.

    .venv/bin/python bench/bench_fmi_ab.py --against REV [--rounds 2] [--repeat 5]

Master, FMU wrapper and block code cannot be swapped inside one process (an
FMU imports the ``rpo`` already loaded), so each side runs in its own fresh
interpreter, alternating, ``--rounds`` times: this tree, and ``REV`` exported
with ``git archive`` and put on ``PYTHONPATH`` in the installed layout
(``rpo`` = ``systems/_root``, ``rpo.blocks`` = ``blocks``, ...). Each child
times, in process CPU (``time.process_time``, best of ``--repeat``), the loop
from the first sample to the end of the run, start-up excluded:

* ``free_drift`` 1200 s (12 000 steps), recorded every 10 s and every step
  (the recording ratio of ``bench_recording.py``, loop only);
* ``truth_loop`` 300 s (3000 ticks of dynamics and controller), every 10 s.

The FMU files are built once from this tree into a temporary folder; REV must
declare the same variables (its code, not the files, runs in its child).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the installed layout (pyproject's package-dir): package -> folder of the checkout
LAYOUT = {"blocks": "blocks", "renderer": "renderer", "fmus": "fmus", "systems": "systems"}

_CHILD = r"""
import sys, tempfile, time
from pathlib import Path
from rpo.systems.master.observers import Observer
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.ssp import read_system
systems, fmus, repeat = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])

class Clock(Observer):
    def on_sample(self, t, row):
        if not hasattr(self, "c"):
            self.c = time.process_time()
    def on_finish(self, ok, message=""):
        self.e = time.process_time()

def loop(name, stop, interval):
    s = read_system(systems / f"{name}.ssd")
    for c in s.components:
        c.fmu = fmus / {"dynamics": "RpoDynamics.fmu", "controller": "RpoController.fmu"}[c.name]
    clock = Clock()
    with tempfile.TemporaryDirectory() as tmp:
        simulate_system(s, RunOptions(stop_time=stop, output_interval=interval, out_dir=Path(tmp) / "o",
                                      observers=[clock]))
    return clock.e - clock.c

loop("free_drift", 10.0, 0.1)  # imports and kernels outside the timing
for name, stop, interval in (("free_drift", 1200.0, 10.0), ("free_drift", 1200.0, 0.1), ("truth_loop", 300.0, 10.0)):
    best = min(loop(name, stop, interval) for _ in range(repeat))
    print(f"{name},{interval},{1e6 * best / round(stop / 0.1):.1f}")
"""


def export(rev: str, folder: Path) -> Path:
    """``rev`` unpacked under ``folder``; returns the folder to put on ``PYTHONPATH``."""
    tree = folder / "tree"
    tree.mkdir()
    archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    package = folder / "path" / "rpo"
    package.mkdir(parents=True)
    for item in (tree / "systems" / "_root").iterdir():
        (package / item.name).symlink_to(item)
    for name, sub in LAYOUT.items():
        (package / name).symlink_to(tree / sub)
    return folder / "path"


def child(fmus: Path, repeat: int, pythonpath: Path | None) -> dict[tuple[str, str], float]:
    """µs per step of each case in a fresh interpreter (``pythonpath``: the other revision)."""
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    out = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT / "systems"), str(fmus), str(repeat)],
                         capture_output=True, text=True, check=True, env=env).stdout
    return {(n, i): float(us) for n, i, us in (line.split(",") for line in out.split())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, metavar="REV", help="git revision to compare with")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from rpo.fmus.build import FMU_DIR, build_fmu

    with tempfile.TemporaryDirectory() as tmp:
        fmus = Path(tmp) / "fmus"
        for script in ("rpo_dynamics_fmu.py", "rpo_controller_fmu.py"):
            build_fmu(FMU_DIR / script, fmus)
        old_path = export(args.against, Path(tmp))
        best: dict[str, dict] = {args.against: {}, "this tree": {}}
        for _ in range(args.rounds):
            for side, path in ((args.against, old_path), ("this tree", None)):
                for key, us in child(fmus, args.repeat, path).items():
                    best[side][key] = min(best[side].get(key, float("inf")), us)
    print(f"loop CPU per step (start-up excluded), best of {args.rounds} rounds x {args.repeat} runs, "
          f"alternating fresh interpreters: {args.against} -> this tree")
    for key in best["this tree"]:
        print(f"  {key[0]:<10} every {key[1]:>5} s: {best[args.against][key]:7.1f} -> "
              f"{best['this tree'][key]:7.1f} us")
    for side in best:
        ratio = best[side][("free_drift", "0.1")] / best[side][("free_drift", "10.0")]
        print(f"  free_drift every step / every 10 s ({side}): {ratio:.2f}x (loop only)")


if __name__ == "__main__":
    main()
