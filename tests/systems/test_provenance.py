"""run.json records what a run was; ``rpo run --again`` repeats it bit for bit."""

from __future__ import annotations

import hashlib
import json
import shutil
import socket
import subprocess
import sys
from datetime import datetime, timedelta, timezone
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

import rpo
from rpo.fmus.locations import REPO, in_checkout
from rpo.systems.errors import SystemStructureError
from rpo.systems.provenance import read_request
from rpo.systems.ssp import write_ssd

pytestmark = pytest.mark.fmu

FREE_DRIFT = Path(rpo.systems.__file__).parent / "free_drift.ssd"


def rpo_cli(*args):
    return subprocess.run([sys.executable, "-m", "rpo.systems.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def test_run_json_records_the_run_and_where_it_ran(tmp_path):
    out = tmp_path / "a"
    args = ["run", "free_drift", "--stop-time", "1", "--out", out, "--output-interval", "0.5",
            "--set", "dynamics.r_TC_H0=0,17,0", "--drop", "dynamics=0.25", "--blackout", "dynamics=0.2:0.4",
            "--seed", "7", "--algorithm", "jacobi", "--no-progress"]
    began = datetime.now(timezone.utc).replace(microsecond=0)
    proc = rpo_cli(*args)
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "run.json").read_text())
    assert record["argv"] == ["rpo", *map(str, args)] and "--seed 7" in record["command_line"]
    req = record["request"]
    assert req["system"] == "free_drift" and Path(req["system_file"]) == FREE_DRIFT.resolve()
    assert req["set"] == ["dynamics.r_TC_H0=0,17,0"] and req["seed"] == 7 and req["algorithm"] == "jacobi"
    assert req["drops"] == [{"component": "dynamics", "fraction": 0.25, "seed": 7}]
    assert req["blackouts"] == [{"component": "dynamics", "start": 0.2, "stop": 0.4}]
    assert req["stop_time"] == 1.0 and req["output_interval"] == 0.5
    assert record["system_sha256"] == hashlib.sha256(FREE_DRIFT.read_bytes()).hexdigest()
    fmu = Path(record["fmus"]["dynamics"]["file"])
    assert record["fmus"]["dynamics"]["guid"] == read_model_description(str(fmu)).guid
    assert record["packages"]["numpy"] == metadata.version("numpy")
    assert record["packages"]["rpo-cosim"] == rpo.__version__
    if in_checkout() and shutil.which("git"):
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
        assert record["git"]["commit"] == head.stdout.strip()
    started = datetime.fromisoformat(record["started_utc"])
    assert started.utcoffset() == timedelta(0) and began <= started <= began + timedelta(minutes=2)
    assert record["host"] == socket.gethostname()
    assert not list(out.glob(".run.json.*"))  # written atomically: no temporary left over


def test_again_repeats_the_run_bit_for_bit(tmp_path):
    first, again, plain = tmp_path / "first", tmp_path / "again", tmp_path / "plain"
    base = ["run", "free_drift", "--stop-time", "3", "--output-interval", "0.5", "--no-progress"]
    assert rpo_cli(*base, "--out", first, "--set", "dynamics.v_TC_H0=0.01,0,0.002").returncode == 0
    proc = rpo_cli("run", "--again", first / "run.json", "--out", again, "--quiet")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert (again / "results.csv").read_bytes() == (first / "results.csv").read_bytes()
    # the set was applied again: without it the results differ
    assert rpo_cli(*base, "--out", plain).returncode == 0
    assert (plain / "results.csv").read_bytes() != (first / "results.csv").read_bytes()
    # into the same folder by default
    before = (first / "results.csv").read_bytes()
    assert rpo_cli("run", "--again", first / "run.json", "--no-progress").returncode == 0
    assert (first / "results.csv").read_bytes() == before


def test_api_writes_run_json_that_the_cli_repeats(tmp_path):
    result = rpo.run("free_drift", stop_time=1.0, out=tmp_path / "api", output_interval=0.5,
                     set={"dynamics.r_TC_H0": np.array([0.0, 17.5, 0.25])})
    record = json.loads((tmp_path / "api" / "run.json").read_text())
    assert record["request"]["set_values"] == {"dynamics.r_TC_H0": [0.0, 17.5, 0.25]}
    np.testing.assert_allclose(result.column("dynamics.r_TC_H")[0], [0.0, 17.5, 0.25], atol=1e-12)  # applied
    proc = rpo_cli("run", "--again", tmp_path / "api" / "run.json", "--out", tmp_path / "cli", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "cli" / "results.csv").read_bytes() == (tmp_path / "api" / "results.csv").read_bytes()


def test_again_refuses_a_changed_system_file_and_extra_options(tmp_path):
    ssd = write_ssd(rpo.load_system("free_drift"), tmp_path / "drift.ssd")  # its FMU where it is built
    out = tmp_path / "out"
    assert rpo_cli("run", ssd, "--stop-time", "0.5", "--out", out, "--no-progress").returncode == 0
    proc = rpo_cli("run", "--again", out / "run.json", "--set", "dynamics.r_TC_H0=0,1,0")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "drop --set" in proc.stderr
    ssd.write_text(ssd.read_text().replace("</ssd:SystemStructureDescription>",
                                           "<!-- edited --></ssd:SystemStructureDescription>"))
    proc = rpo_cli("run", "--again", out / "run.json")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "changed since the run" in proc.stderr and "Traceback" not in proc.stderr


def test_a_structure_built_in_python_is_recorded_but_not_repeatable(tmp_path):
    structure = rpo.load_system("free_drift")
    rpo.run(structure, stop_time=0.2, out=tmp_path, report=False)
    assert json.loads((tmp_path / "run.json").read_text())["request"]["system_file"] is None
    with pytest.raises(SystemStructureError, match="a structure built in Python"):
        read_request(tmp_path)

