"""The example scripts in examples/ run, short, and print what they promise."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def shipped():
    """The project's FMUs built (or rebuilt if stale) once, outside the timed scripts."""
    import rpo

    rpo.load_system("proximity")  # names all four FMUs
    return rpo.load_system


def example(script: str, *args: str) -> str:
    proc = subprocess.run([sys.executable, str(REPO / "examples" / script), *args], capture_output=True,
                          text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_gain_sweep_prints_one_row_per_gain_and_a_stiffer_gain_tracks_closer(shipped):
    shipped("truth_loop")
    out = example("gain_sweep.py", "--stop-time", "100", "--gains", "0.02", "0.1")
    rows = [line.split() for line in out.splitlines()[1:]]
    assert [float(r[0]) for r in rows] == [0.02, 0.1]
    # eq. 7: a steeper sliding surface pulls the position error down
    assert float(rows[1][1]) < float(rows[0][1])


def test_scenario_a_prints_the_report_summary(shipped):
    shipped("motion_estimation")
    out = example("scenario_a.py", "--stop-time", "15")
    assert re.search(r"^images processed\s+\d+", out, re.M)
    err = float(re.search(r"final estimation error \|r_CT_C\| \[m\]\s+(\S+)", out).group(1))
    assert 0.0 <= err < 1.0  # ICP on the first images: decimetres at 18.7 m


def test_read_results_reads_the_csv_back(shipped, tmp_path):
    shipped("free_drift")
    out = example("read_results.py", "--stop-time", "20", "--out", str(tmp_path))
    assert "read 201 rows" in out
    again = example("read_results.py", "--csv", str(tmp_path / "results.csv"))
    assert out.splitlines()[1:] == again.splitlines()  # the same table from the file alone


def test_design_gains_predicts_the_flown_settling(shipped):
    shipped("truth_loop")
    out = example("design_gains.py", "--settling-pos", "30", "--settling-att", "10", "--stop-time", "60")
    assert "k_p=0.1," in out and "k_a1=0.6," in out  # p = 5.834/30 s -> 0.2 1/s, k_p = p/2; 10 s -> k_a1 = 0.6
    rows = {m.group(1): [float(v) for v in m.group(2).split()]
            for m in re.finditer(r"^(position z|attitude x)\s+(.+)$", out, re.M)}
    assert set(rows) == {"position z", "attitude x"}
    for required, predicted, simulated, pm, *_ in rows.values():
        assert simulated == pytest.approx(predicted, rel=0.2)  # the boundary layer's 0.5 m step starts at ~70 % gain
        assert simulated <= required and pm > 60.0
