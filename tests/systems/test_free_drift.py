"""The first shipped system: dynamics alone, in this master, in libcosim and from ``rpo``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.ssp import write_ssd

pytestmark = pytest.mark.fmu
RECORD = [f"dynamics.r_TC_H[{i}]" for i in (1, 2, 3)]


def test_free_drift_agrees_with_libcosim(shipped, tmp_path):
    pytest.importorskip("libcosimpy")
    from rpo.systems.libcosim_run import run_libcosim

    structure = shipped("free_drift")
    write_ssd(structure, tmp_path / "SystemStructure.ssd")
    theirs = run_libcosim(tmp_path / "SystemStructure.ssd", 100.0, structure.base_step, RECORD)
    ours = simulate_system(structure, RunOptions(stop_time=100.0, record=RECORD)).samples
    # one FMU, no connections: the same doSteps in both masters, so round-off only
    for name in RECORD:
        np.testing.assert_allclose(theirs[name], ours[name][1:], rtol=0, atol=1e-9)
    assert abs(ours["dynamics.r_TC_H[2]"][0] - 18.0) < 1e-12  # released 18 m along-track


@pytest.mark.parametrize("setting, message", [
    ("dynamics.m_C=-3.59", "m_C must be > 0, got -3.59"),
    ("dynamics.I_C=0.04,0,0,0,-0.035,0,0,0,0.045", "I_C"),
])
def test_bad_dynamics_parameters_are_one_line_errors(shipped, tmp_path, setting, message):
    shipped("free_drift")  # FMUs built
    proc = subprocess.run([sys.executable, "-m", "rpo.systems.cli", "run", "systems/free_drift.ssd", "--no-progress",
                           "--stop-time", "1", "--out", str(tmp_path), "--set", setting],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("rpo: error:")]
    assert len(lines) == 1 and message in lines[0] and "dynamics at t=0 s" in lines[0], proc.stderr
