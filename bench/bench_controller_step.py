"""The controller's step on the main job's own inputs: this tree against a git revision.

    python bench/bench_controller_step.py [--stop 300] [--against REV] [--n 7] [--runs 1]

1. Runs ``proximity`` for ``--stop`` seconds in this process, ``--runs``
   times with each revision's block in the controller FMU, alternating:
   prints the thread CPU time of ``ControllerBlock.step`` and of the FMU's
   ``do_step`` in place (the main job's modes and cache state), and records
   every step's inputs (the copies, ~2 us a step, count in both figures, equally).
2. Replays the recorded inputs through this tree's block and through the
   block of revision ``REV`` (its ``blocks/controller/block.py`` and
   ``kernels.py``; the rest from this tree), checks that every output of
   every step is the same (``np.array_equal``), and times both back to back,
   alternating, process CPU time, best of ``--n``:

   - the block alone (``step``, its output check included);
   - the step through the FMU wrapper in Python, as a master drives it:
     ``set_real``/``set_boolean`` of the inputs, ``do_step``, ``get_real`` of
     every real output (``BlockFmu``, with the block of each revision).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import rpo  # noqa: E402
from rpo.blocks.controller import block as ctl  # noqa: E402


def in_job(stop: float, cls) -> tuple[dict, list, float, float]:
    """Run ``proximity`` for ``stop`` s with the controller FMU's block of class ``cls``.

    Returns the block's parameters (with ``t0``, ``u0``), every step's
    ``(t, dt, u)``, and the mean thread CPU time [s] of ``cls.step`` and of
    the controller FMU's ``do_step`` (the camera's worker threads run meanwhile).
    """
    steps, cpu_block, params = [], [], {}
    step, initialize = cls.step, cls.initialize

    def recording_step(self, t, dt, u):
        steps.append((t, dt, {k: np.array(v) if isinstance(v, np.ndarray) else v for k, v in u.items()}))
        a = time.thread_time()
        y = step(self, t, dt, u)
        cpu_block.append(time.thread_time() - a)
        return y

    def recording_initialize(self, t0, u):
        params.update(self.params, t0=t0, u0={k: np.array(v) if isinstance(v, np.ndarray) else v
                                              for k, v in u.items()})
        return initialize(self, t0, u)

    _install_fmu_hooks()
    _FMU_HOOK.update(cls=cls, cpu=[])
    cls.step, cls.initialize = recording_step, recording_initialize
    try:
        with tempfile.TemporaryDirectory() as out:
            rpo.run("proximity", stop_time=stop, out=out, progress=False)
    finally:
        cls.step, cls.initialize = step, initialize
    return params, steps, float(np.mean(cpu_block)), float(np.mean(_FMU_HOOK["cpu"]))


#: the controller FMU's block class for the next run, and its do_step times
_FMU_HOOK: dict = {"cls": None, "cpu": []}


def _install_fmu_hooks() -> None:
    """Once per process: pythonfmu keeps the first ``do_step`` it finds, so patch it only once."""
    from rpo.fmus._expose import BlockFmu  # noqa: PLC0415

    if getattr(BlockFmu, "_bench_hooked", False):
        return
    initialize_block, do_step = BlockFmu._initialize_block, BlockFmu.do_step

    def choosing_initialize_block(self):
        if self.block_class.spec is ctl.SPEC:
            self.block_class = _FMU_HOOK["cls"]  # this instance's block: the revision under test
        initialize_block(self)

    def timed_do_step(self, t, dt):
        if self.block_class.spec is not ctl.SPEC:
            return do_step(self, t, dt)
        a = time.thread_time()
        ok = do_step(self, t, dt)
        _FMU_HOOK["cpu"].append(time.thread_time() - a)
        return ok

    BlockFmu._initialize_block, BlockFmu.do_step = choosing_initialize_block, timed_do_step
    BlockFmu._bench_hooked = True


def compare_in_job(stop: float, kits: dict, n: int) -> tuple[dict, list]:
    """Main-job runs alternating the revisions; prints the best mean per step of each."""
    best = {name: [float("inf")] * 2 for name in kits}
    for _ in range(n):
        for name, cls in kits.items():
            params, steps, block, fmu = in_job(stop, cls)
            best[name] = [min(best[name][0], block), min(best[name][1], fmu)]
    print(f"in the main job ({stop:g} s, {len(steps)} steps, {sum(not u['est_valid'] for _, _, u in steps)} "
          f"with est_valid false), thread CPU mean per step, best of {n} runs each, alternating:")
    for name, (block, fmu) in best.items():
        print(f"  {name}: ControllerBlock.step {1e6 * block:.1f} us, the FMU's do_step {1e6 * fmu:.1f} us")
    return params, steps


def old_block_class(rev: str):
    """``ControllerBlock`` of revision ``rev`` (its block.py and kernels.py, in a temporary folder)."""
    folder = Path(tempfile.mkdtemp())
    for name in ("block.py", "kernels.py"):
        src = subprocess.run(["git", "show", f"{rev}:blocks/controller/{name}"], capture_output=True,
                             check=True, cwd=ROOT).stdout
        (folder / name).write_bytes(src)
    spec = importlib.util.spec_from_file_location(f"old_controller_block_{rev}", folder / "block.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ControllerBlock


def replay(cls, params: dict, steps: list) -> list:
    """Outputs of a fresh block of ``cls`` over the recorded steps (the initial ones first)."""
    block = cls({k: v for k, v in params.items() if k not in ("t0", "u0")})
    ys = [block.initialize(params["t0"], params["u0"])]
    ys += [block.step(t, dt, u) for t, dt, u in steps]
    return ys


def same_outputs(a: list, b: list) -> int:
    """Number of steps compared; raises AssertionError at the first output that differs."""
    assert len(a) == len(b)
    for i, (ya, yb) in enumerate(zip(a, b)):
        assert set(ya) == set(yb), f"step {i}: ports {sorted(set(ya) ^ set(yb))}"
        for name in ya:
            assert np.array_equal(np.asarray(ya[name]), np.asarray(yb[name])), f"step {i}: {name} differs"
    return len(a)


def fmu_driver(cls, params: dict, steps: list):
    """A function running the recorded steps through ``RpoController`` with a block of ``cls``."""
    from rpo.fmus.rpo_controller_fmu import RpoController  # noqa: PLC0415

    fmu = RpoController(instance_name="ctl", resources=".")
    fmu.setup_experiment(0.0, None, None)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    vr = {v.name: v.value_reference for v in fmu.vars.values()}
    spec = ctl.SPEC
    real_in = [n for p in spec.inputs if p.kind == "real" for n in p.fmi_names]
    in_vrs, valid_vr = [vr[n] for n in real_in], [vr["est_valid"]]
    out_vrs = [vr[n] for p in spec.outputs if p.kind == "real" for n in p.fmi_names]
    rows = [(t, dt, np.concatenate([u[p.name] for p in spec.inputs if p.kind == "real"]).tolist(),
             [bool(u["est_valid"])]) for t, dt, u in steps]

    def run() -> None:
        fmu.block = cls({k: v for k, v in params.items() if k not in ("t0", "u0")})
        fmu.block.initialize(params["t0"], params["u0"])
        for t, dt, values, valid in rows:
            fmu.set_real(in_vrs, values)
            fmu.set_boolean(valid_vr, valid)
            fmu.do_step(t, dt)
            fmu.get_real(out_vrs)

    return run


def best_of(runs: dict, n: int) -> dict:
    """Process CPU time of each function in ``runs``, best of ``n``, alternating."""
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(n):
        for name, run in runs.items():
            t = time.process_time()
            run()
            best[name] = min(best[name], time.process_time() - t)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=300.0, help="main-job seconds to record (default 300)")
    ap.add_argument("--against", metavar="REV", default="HEAD", help="revision to compare with (default HEAD)")
    ap.add_argument("--n", type=int, default=7, help="timing rounds of the replay, best of N (default 7)")
    ap.add_argument("--runs", type=int, default=1, help="main-job runs per revision (default 1)")
    args = ap.parse_args(argv)
    kits = {args.against: old_block_class(args.against), "this tree": ctl.ControllerBlock}
    params, steps = compare_in_job(args.stop, kits, args.runs)
    outputs = {name: replay(cls, params, steps) for name, cls in kits.items()}
    print(f"outputs identical over {same_outputs(*outputs.values())} steps (every port, np.array_equal)")
    n = len(steps)
    block = best_of({name: (lambda cls=cls: replay(cls, params, steps)) for name, cls in kits.items()}, args.n)
    fmi = best_of({name: fmu_driver(cls, params, steps) for name, cls in kits.items()}, args.n)
    for label, best in (("block step", block), ("FMU step (set, do_step, get)", fmi)):
        a, b = (1e6 * best[k] / n for k in kits)
        print(f"{label}, process CPU best of {args.n} x {n}: {args.against} {a:.1f} us -> this tree {b:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
