"""The campaign report: Wilson interval, percentiles, worst cases, the page and its figures."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from rpo.systems.campaign.report import load, percentiles, wilson_interval, worst_cases, write_report  # noqa: E402
from rpo.systems.campaign.spec import parse_campaign  # noqa: E402
from rpo.systems.campaign.table import merge, schema, write_part  # noqa: E402

TEXT = """
[campaign]
name = "synthetic"
system = "free_drift"
stop_time = 10.0
runs = 40
seed = 7

[dispersions."dynamics.r_TC_H0"]
kind = "ball"
center = [0, 18, 0]
radius = 2.0

[dispersions."dynamics.gyro_seed"]
kind = "seed"

[metrics.final_y]
column = "dynamics.r_TC_H[2]"
reduce = "final"

[metrics.max_range]
column = "dynamics.r_TC_H"
reduce = "max_abs"

[criteria]
max_range = { max = 18.5 }
"""


def _campaign():
    c = parse_campaign(TEXT)
    cols = {"dynamics.r_TC_H0": tuple(f"dynamics.r_TC_H0[{i}]" for i in (1, 2, 3)),
            "dynamics.gyro_seed": ("dynamics.gyro_seed",)}
    types = {"dynamics.r_TC_H0": "Real", "dynamics.gyro_seed": "Integer"}
    return replace(c, dispersions=tuple(replace(d, columns=cols[d.target], fmi_type=types[d.target])
                                        for d in c.dispersions))


def _row(i: int, r0: np.ndarray, status: str = "ok") -> dict:
    y = float(np.linalg.norm(r0))
    row = {"index": i, "seed": 1000 + i, "dynamics.gyro_seed": i, "status": status, "worker": f"host:{i % 2}",
           "wall_time": 1.0 + 0.01 * i, "command": f"rpo run free_drift --set dynamics.r_TC_H0={i}"}
    for k in range(3):
        row[f"dynamics.r_TC_H0[{k + 1}]"] = float(r0[k])
        row[f"readback:dynamics.r_TC_H0[{k + 1}]"] = float(r0[k]) if status == "ok" else None
    if status == "ok":
        row.update(final_y=float(r0[1]), max_range=y, **{"pass:max_range": y <= 18.5})
        row.update(passed=y <= 18.5, reason="" if y <= 18.5 else f"max_range = {y} > 18.5")
    else:
        row.update(passed=False, reason=f"FmuStepError: dynamics at t={i}.5 s: doStep returned fmi2Error")
    return row


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """40 runs: 2 failed (runs 3 and 17), the rest passed or outside max_range <= 18.5 m."""
    out = tmp_path_factory.mktemp("campaign")
    c = _campaign()
    sch = schema(c)
    rng = np.random.default_rng(1)
    for i in range(40):
        r0 = np.array([0.0, 18.0, 0.0]) + rng.uniform(-1.2, 1.2, 3)
        write_part(out, _row(i, r0, "failed" if i in (3, 17) else "ok"), sch)
    merge(out, sch)
    return out


def test_wilson_interval_known_values():
    # Wilson's bounds are the roots p of (k/n - p)^2 = z^2 p (1 - p) / n: solve that quadratic independently
    k, n, z = 8, 10, 1.96
    a, b, c = 1 + z * z / n, -(2 * k / n + z * z / n), (k / n) ** 2
    np.testing.assert_allclose(wilson_interval(k, n, z), sorted(np.roots([a, b, c]).real), rtol=1e-12)
    # the textbook value for 8/10 at 95 %: [0.4902, 0.9433]
    np.testing.assert_allclose(wilson_interval(8, 10), [0.4902, 0.9433], atol=5e-5)
    # all successes: the upper bound is 1, the lower n / (n + z^2)
    lo, hi = wilson_interval(40, 40)
    assert hi == 1.0 and lo == pytest.approx(40 / (40 + 1.959963984540054 ** 2))
    lo, hi = wilson_interval(0, 40)
    assert lo == 0.0 and hi == pytest.approx(1.959963984540054 ** 2 / (40 + 1.959963984540054 ** 2))


def test_wilson_interval_rejects_impossible_counts():
    with pytest.raises(ValueError, match="k=5, n=4"):
        wilson_interval(5, 4)


def test_percentiles_skip_missing_values():
    assert percentiles(np.array([1.0, np.nan, 3.0, 2.0]), (0, 50, 100)) == [1.0, 2.0, 3.0]
    assert all(math.isnan(x) for x in percentiles(np.array([np.nan]), (50,)))


def test_worst_cases_put_failures_first_then_violations(folder):
    t = load(folder, units=False)
    worst = worst_cases(t, 6)
    index = t.columns["index"]
    assert [int(index[i]) for i in worst[:2]] == [3, 17]
    outside = [i for i in worst[2:] if not t.columns["passed"][i]]
    ranges = t.columns["max_range"][outside]
    assert list(ranges) == sorted(ranges, reverse=True) and len(outside) > 0
    # every not-passed run ranks before every passed run
    flags = [bool(t.columns["passed"][i]) for i in worst_cases(t, 40)]
    assert flags == sorted(flags)


def test_report_page_and_figures(folder):
    path = write_report(folder, campaign_file="campaigns/synthetic.toml", n_worst=3)
    text = path.read_text()
    t = load(folder, units=False)
    k = int(t.columns["passed"].sum())
    lo, hi = wilson_interval(k, 40)
    assert f"**Success rate: {k}/40 = {100 * k / 40:.1f} %** (95 % Wilson interval {100 * lo:.1f} %" in text
    assert f"rpo campaign campaigns/synthetic.toml --out {folder} --runs 40 --rerun 3" in text
    assert "rpo run free_drift --set dynamics.r_TC_H0=3" in text
    assert "| 2 | FmuStepError: dynamics at t=" in text  # the two failures grouped as one reason
    assert "| `max_range` | m | <= 18.5 | 38 |" in text  # unit from the FMU, 38 finished runs
    for png in ("histograms.png", "scatter_final_y.png", "scatter_max_range.png"):
        assert (folder / "figures" / png).stat().st_size > 10_000
        assert f"figures/{png}" in text


def test_campaign_report_command(folder, capsys):
    from rpo.systems.campaign.report import main as report_main
    from rpo.systems.cli import main

    (folder / "report.md").unlink(missing_ok=True)
    assert main(["campaign-report", str(folder), "--worst", "1"]) == 0
    assert (folder / "report.md").read_text().count("### Run ") == 1
    assert report_main([str(folder / "nowhere")]) == 2
    assert "nowhere: no campaign table here" in capsys.readouterr().err
