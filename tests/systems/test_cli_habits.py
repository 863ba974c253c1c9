"""What people expect of a command: --version, --quiet, --output-variables, log-friendly progress, clear errors."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import pytest

import rpo
from rpo.systems.master.observers import ProgressBar
from rpo.systems.master.progress import ProgressLines, progress_observer
from rpo.systems.reports.common import SUMMARY_UNITS, write_summary


def rpo_cli(*args):
    return subprocess.run([sys.executable, "-m", "rpo.systems.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def one_line_error(proc, *fragments):
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("rpo: error:")]
    assert len(errors) == 1, proc.stderr
    for fragment in fragments:
        assert fragment in errors[0]


def header(path):
    with open(path, newline="") as f:
        return next(csv.reader(f))


def test_version():
    proc = rpo_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"rpo-cosim {rpo.__version__}"


@pytest.mark.fmu
@pytest.mark.parametrize("where", ["after", "before"])
def test_quiet_prints_nothing_on_success(tmp_path, where):
    run = ["run", "free_drift", "--stop-time", "1", "--out", tmp_path]
    proc = rpo_cli(*(run + ["--quiet"] if where == "after" else ["--quiet", *run]))
    assert proc.returncode == 0 and proc.stdout == "" and proc.stderr == ""
    assert (tmp_path / "summary.json").is_file()  # quiet, not idle
    # errors still reach stderr, one line
    proc = rpo_cli("run", "free_drift", "--quiet", "--out", tmp_path / "e", "--set", "dynamics.nope=1")
    assert proc.stderr.count("\n") == 1
    one_line_error(proc, "nope")


@pytest.mark.fmu
def test_output_variables_select_the_columns(tmp_path):
    proc = rpo_cli("run", "free_drift", "--stop-time", "0.5", "--out", tmp_path, "--no-progress",
                   "--output-variables", "dynamics.r_TC_H*", "dynamics.q_TC[4]")
    assert proc.returncode == 0, proc.stderr
    assert header(tmp_path / "results.csv") == ["time", "dynamics.r_TC_H[1]", "dynamics.r_TC_H[2]",
                                                 "dynamics.r_TC_H[3]", "dynamics.q_TC[4]"]
    assert json.loads((tmp_path / "run.json").read_text())["request"]["output_variables"] == \
        ["dynamics.r_TC_H*", "dynamics.q_TC[4]"]
    # brackets are literal in a pattern: element 2 of every vector named r_*
    proc = rpo_cli("run", "free_drift", "--stop-time", "0.5", "--out", tmp_path / "b", "--no-progress",
                   "--output-variables", "*.r_*[2]")
    assert proc.returncode == 0, proc.stderr
    assert header(tmp_path / "b" / "results.csv") == ["time", "dynamics.r_TC_H[2]", "dynamics.r_CT_C[2]"]
    one_line_error(rpo_cli("run", "free_drift", "--no-progress", "--out", tmp_path / "c",
                           "--output-variables", "dynamics.nothing*"),
                   "dynamics.nothing*", "matches no non-String variable")


@pytest.mark.fmu
def test_progress_off_a_terminal_is_plain_lines(tmp_path):
    proc = rpo_cli("run", "free_drift", "--stop-time", "20", "--out", tmp_path)  # stderr is a pipe here
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("free_drift:")]
    assert [line.split()[1] for line in lines] == [f"{p}%" for p in range(10, 101, 10)]


def test_progress_lines_one_per_tenth_and_a_bar_on_a_terminal():
    stream = io.StringIO()
    lines = ProgressLines("x", stream)
    lines.on_start([], 100.0, 200.0)
    for t in (100.0, 104.0, 109.9, 110.0, 135.0, 138.0, 200.0):  # 135 passes 20 % and 30 %: one line
        lines.on_progress(t)
    assert [line.split()[1] for line in stream.getvalue().splitlines()] == ["10%", "35%", "100%"]

    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert isinstance(progress_observer("x", Tty()), ProgressBar)
    assert isinstance(progress_observer("x", io.StringIO()), ProgressLines)


def test_build_of_an_unknown_fmu_is_one_line_and_builds_nothing(tmp_path):
    proc = rpo_cli("build", "NoSuch", "--out", tmp_path)
    one_line_error(proc, "'NoSuch'", "dynamics")
    assert list(tmp_path.iterdir()) == []


def test_render_time_without_results_is_one_line():
    one_line_error(rpo_cli("render", "--time", "450"), "--time 450 needs --results")


def test_summary_json_is_keys_values_units_and_labels(tmp_path):
    data = write_summary(tmp_path, "t", {"drift": ("drift |r(end) - r(0)| [m]", 0.25),
                                         "images_processed": ("images processed", 3),
                                         "old style [deg]": 1.5})
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == data and data["values"] == {"drift": 0.25, "images_processed": 3, "old_style": 1.5}
    assert data["units"] == {"drift": "m", "images_processed": "1", "old_style": "deg"}
    text = (tmp_path / "summary.txt").read_text()
    assert "drift |r(end) - r(0)| [m]  0.25" in text and "drift\n" not in text  # people read the labels
    assert all(key.isidentifier() and key == key.strip("_") for key in SUMMARY_UNITS)
    with pytest.raises(KeyError, match="no_such_key"):
        write_summary(tmp_path, "t", {"no_such_key": ("x [m]", 1.0)})
