"""The ``rpo`` command: bad input gives one clear line, a non-zero exit, no traceback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv

from rpo.systems.ssp import write_ssd
from rpo.systems.structure import Connection, SystemStructure

pytestmark = pytest.mark.fmu


def rpo(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rpo.systems.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


def ramp_system(ramp_fmu, tmp_path, **changes):
    s = SystemStructure("ramps", base_step=0.1, stop_time=1.0)
    s.add("a", ramp_fmu, changes.get("step", 0.1), **changes.get("params", {}))
    s.add("b", changes.get("fmu", ramp_fmu), 0.2)
    s.connect("a.y", "b.x_in")
    for con in changes.get("extra", []):
        s.connections.append(con)
    return write_ssd(s, tmp_path / "ramps.ssd")


def assert_one_line_error(proc, *fragments):
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    err = [line for line in proc.stderr.splitlines() if line.startswith("rpo: error:")]
    assert len(err) == 1, proc.stderr
    for fragment in fragments:
        assert fragment in err[0]


def test_run_writes_results(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path), "--out", tmp_path / "out", "--no-progress",
               "--set", "a.k=3")
    assert proc.returncode == 0, proc.stderr
    data = read_csv(tmp_path / "out" / "results.csv")
    assert data["a.y"][-1] == pytest.approx(30.0)  # 10 steps of k = 3


def test_missing_fmu(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path, fmu=tmp_path / "nowhere.fmu"), "--no-progress")
    assert_one_line_error(proc, "FMU file not found", "nowhere.fmu")


def test_unknown_variable_in_connection(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path, extra=[Connection("a", "y", "b", "nope")]), "--no-progress")
    assert_one_line_error(proc, "unknown variable b.nope")


def test_step_not_a_multiple_of_base_step(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path, step=0.15), "--no-progress")
    assert_one_line_error(proc, "a: step 0.15 s is not a positive integer multiple of the base step 0.1 s")


def test_negative_parameter(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path), "--no-progress", "--set", "a.mass=-2")
    assert_one_line_error(proc, "mass must be > 0, got -2.0", "a at t=0 s")


def test_unknown_parameter(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path), "--no-progress", "--set", "a.nope=1")
    assert_one_line_error(proc, "a: unknown variable 'nope'")


def test_malformed_ssd(tmp_path):
    bad = tmp_path / "bad.ssd"
    bad.write_text("<ssd:SystemStructureDescription")
    assert_one_line_error(rpo("run", bad, "--no-progress"), "bad.ssd", "malformed XML")


def test_info_lists_units_and_descriptions(ramp_fmu, tmp_path):
    proc = rpo("info", ramp_fmu)
    assert proc.returncode == 0
    assert "v_out[2]" in proc.stdout and "[1] v_in at step start" in proc.stdout
    proc = rpo("info", ramp_system(ramp_fmu, tmp_path))
    assert proc.returncode == 0 and "a.y -> b.x_in" in proc.stdout
    assert_one_line_error(rpo("info", tmp_path / "missing.fmu"), "file not found")


def test_blackout_from_the_command_line(ramp_fmu, tmp_path):
    proc = rpo("run", ramp_system(ramp_fmu, tmp_path), "--out", tmp_path / "out", "--no-progress",
               "--blackout", "a=0.3:0.6")
    assert proc.returncode == 0, proc.stderr
    data = read_csv(tmp_path / "out" / "results.csv")
    # b (0.2 s steps) reads a.y at its steps; a's outputs from the steps starting at 0.3, 0.4
    # and 0.5 s are dropped, so b's step at 0.4 s still sees a.y = 3 (from a's step at 0.2 s),
    # where it would see 5 without the blackout; recorded at 0.6 s
    assert data["b.x_out"][np.isclose(data["time"], 0.6)][0] == 3.0
    assert_one_line_error(rpo("run", ramp_system(ramp_fmu, tmp_path), "--no-progress", "--drop", "a=x"),
                          "bad fault option")
