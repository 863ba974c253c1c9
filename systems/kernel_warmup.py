"""Compile a system's cold numba kernels on both cores, before its run (issue 13.6).

With an empty cache numba compiles the kernels of the camera, the dynamics
and the controller one after the other as the run first calls them, on one
core: measured cold on the 2-core machine (2026-12-15), the camera's block
takes 14.8 s to its first picture, the dynamics' 10.2 s and the
controller's 11.1 s to their first step (18:11, a slower moment, after their kernels
lost the slice assignments that compiled numba's error formatting: camera 16.9 s,
dynamics 7.9 s, controller 6.5 s). This module runs those first calls
in two helper processes side by side, the camera in one and the dynamics
and the controller in the other, so that the run itself then loads every
kernel from the cache.

A helper builds the block with its default parameters: the kernels are
compiled for the argument types, which the FMU's block shares with it. A
kernel only another setting reaches is compiled by the run as before. A
helper that fails costs nothing but the time: the run compiles what is
missing.

    python -m rpo.systems.kernel_warmup camera dynamics controller
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Iterable

__all__ = ["GROUPS", "helper_groups", "warm_cold_kernels", "warm_side_by_side"]

#: FMU file name -> the block this module warms for it
BLOCKS = {"RpoCamera.fmu": "camera", "RpoDynamics.fmu": "dynamics", "RpoController.fmu": "controller"}
#: blocks per helper process: the camera's 16.9 s against the dynamics' and controller's 7.9 + 6.5 s (18:11)
GROUPS = (("camera",), ("dynamics", "controller"))


def _first_calls(block: str) -> None:
    """Build one block with its defaults and make the calls that compile its kernels."""
    import numpy as np

    if block == "camera":
        from rpo.renderer.block import CameraBlock

        pose = {"r_CT_C": np.array([0.0, -18.0, 0.0]), "q_TC": np.array([0.0, 0.0, 0.0, 1.0]),
                "sun_C": np.array([0.3, -0.8, 0.5])}
        camera = CameraBlock({})
        camera.initialize(0.0, pose)
        camera.step(5.0, 5.0, pose)
    elif block == "dynamics":
        from rpo.blocks.dynamics.block import DynamicsBlock

        dynamics = DynamicsBlock({})
        dynamics.initialize(0.0, {})
        dynamics.step(0.0, 0.1, {})
    elif block == "controller":
        from rpo.blocks.controller.block import ControllerBlock

        controller = ControllerBlock({})
        controller.initialize(0.0, {})
        controller.step(0.0, 0.1, {})
    else:
        raise ValueError(f"no kernels to warm for block {block!r}; known: camera, dynamics, controller")


def helper_groups(fmu_names: Iterable[str | Path]) -> list[list[str]]:
    """The blocks each helper would warm for these FMUs: only cold ones, and only with work for both.

    Parameters
    ----------
    fmu_names : iterable of str or Path
        The system's FMU files (only their names are read).

    Returns
    -------
    list of list of str
        Two groups of block names, or none: with one group (say only the
        dynamics is cold) a helper would only add its own start-up, so the
        run compiles as before.
    """
    from rpo.systems.kernel_cache import cold_kernels

    wanted = {BLOCKS[Path(n).name] for n in fmu_names if Path(n).name in BLOCKS and cold_kernels([n])}
    groups = [[b for b in group if b in wanted] for group in GROUPS]
    groups = [g for g in groups if g]
    return groups if len(groups) >= 2 else []


def warm_side_by_side(groups: list[list[str]], timeout: float = 900.0) -> list[str]:
    """Compile the kernels of these groups of blocks in one process each, all at once; wait for them.

    Parameters
    ----------
    groups : list of list of str
        Block names per helper, as :func:`helper_groups` gives them (none: nothing to do).
    timeout : float
        Longest wait for a helper [s]; one still running then is stopped.

    Returns
    -------
    list of str
        One line per helper that failed (empty when every one finished);
        the caller's run compiles what they left.
    """
    helpers = [(blocks, subprocess.Popen([sys.executable, "-m", "rpo.systems.kernel_warmup", *blocks],
                                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
               for blocks in groups]
    failures = []
    deadline = time.monotonic() + timeout
    for blocks, proc in helpers:
        try:
            _, err = proc.communicate(timeout=max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            failures.append(f"compiling the {', '.join(blocks)} kernels: still running after {timeout:g} s, stopped")
            continue
        if proc.returncode != 0:
            last = (err.strip().splitlines() or ["no message"])[-1]
            failures.append(f"compiling the {', '.join(blocks)} kernels failed (exit {proc.returncode}): {last}")
    return failures


def warm_cold_kernels(fmus: Iterable[str | Path], say: Callable[[str], None] | None = None) -> None:
    """Before a run: say that numba compiles first (it is silent), on both cores when two helpers have work.

    What ``rpo run`` and :func:`rpo.run` do with a cold cache. Nothing when every
    kernel of these FMUs is warm.

    Parameters
    ----------
    fmus : iterable of str or Path
        The system's FMU files.
    say : callable, optional
        Receives each information line (none: silent).
    """
    from rpo.systems.kernel_cache import cold_kernels, numba_cache_dir

    fmus = list(fmus)
    if not cold_kernels(fmus):
        return
    say = say or (lambda line: None)
    groups = helper_groups(fmus)
    say(f"rpo: first run of this code here: numba compiles its kernels into {numba_cache_dir()}"
        + (", on both cores (about 15-20 s" if groups else " (about 10-25 s more")
        + ", once; `rpo build` does it ahead)")
    if not groups:
        return
    t_warm = time.perf_counter()
    failures = warm_side_by_side(groups)
    for line in failures:
        say(f"rpo: {line}; the run compiles what is missing")
    if not failures:
        say(f"rpo: kernels compiled in {time.perf_counter() - t_warm:.1f} s")


def main(argv: list[str]) -> int:
    """Warm the blocks named in ``argv`` in this process."""
    for block in argv:
        _first_calls(block)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
