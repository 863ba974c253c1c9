"""Run a system file in libcosim (``libcosimpy``): the reference *other* FMI master.

Used by the tests that check that the project's FMUs and ``.ssd`` files work
unchanged in another tool, and by ``docs/other-tools.md``. libcosim's fixed-step
algorithm is Jacobi-like and publishes a slow slave's outputs at the end of
its step, so in a loop its trajectories differ from the Gauss-Seidel master by
up to one step of delay: compare with a tolerance that says so, or with the
rpo master's ``end-of-step`` algorithm, which publishes the same way and
agrees to round-off.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from rpo.systems.errors import SystemStructureError

NANO = 1_000_000_000


def run_libcosim(system: str | Path, stop_time: float, base_step: float, record: Sequence[str]) -> np.ndarray:
    """Simulate ``system`` (an ``.ssd`` file or its folder) until ``stop_time``.

    Parameters
    ----------
    record : sequence of str
        ``"component.variable"`` Real variables to sample after every base step.

    Returns
    -------
    ndarray
        Structured array with ``time`` and one column per recorded variable,
        from ``t = base_step`` to ``stop_time``.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    folder = Path(system).parent if Path(system).suffix == ".ssd" else Path(system)
    if Path(system).suffix == ".ssd" and Path(system).name != "SystemStructure.ssd":
        raise SystemStructureError("libcosim reads a folder holding SystemStructure.ssd", Path(system).name)
    execution = CosimExecution.from_ssp_file(str(folder))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    plan = []
    for item in record:
        comp, _, var = item.partition(".")
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index[comp])}
        plan.append((index[comp], refs[var]))
    n = int(round(stop_time / base_step))
    rows = []
    for k in range(1, n + 1):
        if not execution.step(1):
            raise SystemStructureError(f"libcosim step failed at t={k * base_step:.6g} s", "libcosim")
        rows.append((k * base_step, *(observer.last_real_values(i, [r])[0] for i, r in plan)))
    dtype = [("time", float)] + [(name, float) for name in record]
    return np.array(rows, dtype=dtype)
