"""The campaign report's figures and envelope section on a synthetic table (no FMU)."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.systems.campaign.envelope import envelope_lines, pooled_rate
from rpo.systems.campaign.plots import histogram_figure, rate_bins, scatter_figure, success_rate
from rpo.systems.campaign.report import CampaignTable, wilson_interval

FILE = """
[campaign]
system = "motion_estimation"
stop_time = 10.0
runs = 40
seed = 1
[dispersions."camera.seed"]
kind = "seed"
[metrics.range]
summary = "initial_range"
[metrics.converged]
summary = "converged"
[metrics.att_err]
summary = "attitude_error_final"
[metrics.reliable_images]
summary = "measurements_reliable"
[metrics.false_reliable]
summary = "false_reliable"
[criteria]
converged = { min = 1.0 }
"""


@pytest.fixture(scope="module")
def table():
    """40 runs over range 6-40 m: converged below 20 m, 3 failed runs (no metrics)."""
    rng = np.random.default_rng(3)
    n = 40
    rng_m = np.linspace(6.0, 40.0, n)
    converged = (rng_m < 20.0).astype(float)
    att = np.where(converged > 0, rng.uniform(0.3, 1.5, n), rng.uniform(20.0, 180.0, n))
    status = np.array(["ok"] * n, dtype=object)
    status[[5, 20, 33]] = "failed"
    cols = {"index": np.arange(n), "range": rng_m, "dynamics.x": rng.uniform(-1.0, 1.0, n), "converged": converged,
            "att_err": att,
            "reliable_images": np.full(n, 20.0), "false_reliable": (np.arange(n) % 10 == 0).astype(float),
            "status": status, "passed": (converged > 0) & (status == "ok")}
    for name in ("converged", "att_err", "false_reliable", "reliable_images"):
        cols[name][status != "ok"] = np.nan
    cols["range"][status != "ok"] = np.nan  # failed runs have no metric (conditions are metrics too)
    return CampaignTable(name="synthetic", system="motion_estimation", columns=cols,
                         dispersed=["dynamics.x", "camera.seed"],
                         metrics=["range", "converged", "att_err", "reliable_images", "false_reliable"],
                         criteria={"converged": {"min": 1.0}}, seeds=["camera.seed"],
                         units={"range": "m", "att_err": "deg"}, file=FILE, runs=n)


def test_failed_runs_are_drawn_inside_the_panel_below_the_data(table):
    fig = scatter_figure(table, "att_err", ["dynamics.x", "range"])
    ax = fig.axes[0]
    failed = next(c for c in ax.collections if c.get_label().startswith("failed"))
    y_fail = np.asarray(failed.get_offsets())[:, 1]
    lo, hi = ax.get_ylim()
    finite = table.columns["att_err"][np.isfinite(table.columns["att_err"])]
    assert len(y_fail) == 3 and np.all((y_fail > lo) & (y_fail < finite.min()))  # inside, and not on the data
    assert ax.get_yscale() == "log" and hi > finite.max()  # 0.3 to 180 deg: a log axis holds both
    np.testing.assert_array_equal(np.asarray(failed.get_offsets())[:, 0], table.columns["dynamics.x"][[5, 20, 33]])
    # a condition the failed runs never reported: not placed at a made-up x, but said
    assert [t.get_text() for t in fig.axes[1].texts] == ["3 failed: no value"]


def test_histogram_ticks_are_whole_run_counts_and_integer_metrics_get_integer_bins(table):
    fig = histogram_figure(table)
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        ticks = [y for y in ax.get_yticks() if ax.get_ylim()[0] <= y <= ax.get_ylim()[1]]
        assert ticks and all(float(y).is_integer() for y in ticks), ax.get_xlabel()
    ax = next(a for a in fig.axes if a.get_xlabel().startswith("false_reliable"))
    lefts = sorted({round(p.get_x(), 9) for p in ax.patches})
    assert lefts == [-0.5, 0.5]  # bars centred on 0 and 1, one per whole number
    assert all(float(x).is_integer() for x in ax.get_xticks())


def test_rate_bins_count_every_run_once():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, np.nan])
    ok = np.array([True, False, True, True, False, True, True])
    bins = rate_bins(x, ok, n_bins=5)
    assert [(k, n) for _, _, k, n in bins] == [(1, 1), (0, 1), (1, 1), (1, 1), (1, 2)]  # 5.0 in the last bin
    assert bins[0][0] == 0.0 and bins[-1][1] == 5.0


def test_envelope_section_pools_the_false_reliable_rate(table, tmp_path):
    k, n = pooled_rate(table, "false_reliable", "reliable_images")
    assert (k, n) == (3, 740)  # runs 0, 10 and 30 (20 failed), of 37 finished runs with 20 each
    lines = "\n".join(envelope_lines(table, wilson_interval))
    lo, hi = wilson_interval(3, 740)
    assert f"**False-reliable rate: 3/740 = 0.41 %** of the reliable" in lines
    assert f"interval {100 * lo:.2f} % to {100 * hi:.2f} %" in lines
    assert "- `range` [m]: 6-" in lines and "figures/success_rate.png" in lines
    assert success_rate(table, ["range"], tmp_path / "s.png", wilson_interval).stat().st_size > 10_000
