"""One run: the read-back check (Basilisk #1164), failures as rows, the run process's timeout."""

from __future__ import annotations

import math

import pytest

from rpo.systems.campaign import runner
from rpo.systems.campaign.execute import cases
from rpo.systems.campaign.process import RunProcess

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def case0(tiny, tmp_path_factory):
    campaign, fmu_dir = tiny
    return cases(campaign, tmp_path_factory.mktemp("c"), fmu_dir)[0]


def test_drawn_values_are_read_back_from_the_fmus(case0):
    row = runner.run_case(case0)
    assert row["status"] == "ok", row["reason"]
    for col, drawn in case0["values"].items():
        assert row[runner.READBACK + col] == drawn  # exact: FMI Reals are doubles
    # the metric is of the dispersed run: the range starts at |r_TC_H0| and drifts only a little in 10 s
    r0 = math.dist([0, 0, 0], [case0["values"][f"dynamics.r_TC_H0[{k}]"] for k in (1, 2, 3)])
    assert abs(row["final_range"] - r0) < 0.2 and abs(r0 - 18.0) > 1e-3


@pytest.mark.parametrize("bug", ["dropped", "elements swapped"])
def test_a_dispersion_that_never_reached_its_fmu_fails_the_run(case0, monkeypatch, bug):
    """A wrong name mapping (the Basilisk #1164 lesson): the run must fail, naming the value."""
    def wrong(values):
        out = dict(values)
        if bug == "dropped":  # silently never applied: the FMU keeps the system file's 18.0
            del out["dynamics.r_TC_H0[2]"]
        else:  # a vector applied in the wrong element order
            out["dynamics.r_TC_H0[1]"], out["dynamics.r_TC_H0[3]"] = values["dynamics.r_TC_H0[3]"], \
                values["dynamics.r_TC_H0[1]"]
        return out
    monkeypatch.setattr(runner, "to_settings", wrong)
    row = runner.run_case(case0)
    assert row["status"] == "failed" and not row["passed"]
    assert row["reason"].startswith("read-back mismatch: dynamics.r_TC_H0[")
    if bug == "dropped":
        assert row["reason"].endswith("the FMU holds 18.0") and row[runner.READBACK + "dynamics.r_TC_H0[2]"] == 18.0


def test_an_fmu_error_is_a_failed_row_with_one_line(tiny, tmp_path):
    campaign, fmu_dir = tiny
    last = cases(campaign, tmp_path, fmu_dir)[7]  # ecc = 1.5: the dynamics FMU refuses to initialise
    row = runner.run_case(last)
    assert row["status"] == "failed" and not row["passed"] and row["final_range"] is None
    assert "dynamics" in row["reason"] and "ecc must be <= 0.9, got 1.5" in row["reason"]
    assert "\n" not in row["reason"]


def test_a_run_past_its_timeout_is_killed_and_the_next_runs(tiny, tmp_path):
    campaign, fmu_dir = tiny
    case = cases(campaign, tmp_path, fmu_dir)[0]
    proc = RunProcess()
    try:
        assert proc.run(case, timeout=60.0)["status"] == "ok"  # start-up and imports paid here
        # a 3000 s free drift takes several seconds: far past 0.3 s
        slow = {**case, "text": case["text"].replace("stop_time = 10.0", "stop_time = 3000.0")}
        row = proc.run(slow, timeout=0.3)
        assert row["status"] == "timeout" and "timeout: no result after 0.3 s" in row["reason"]
        assert proc.proc is None  # killed: nothing of that run lingers
        assert proc.run(case, timeout=60.0)["status"] == "ok"
    finally:
        proc.close()
