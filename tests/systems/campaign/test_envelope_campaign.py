"""The envelope study's tooling end to end: four short scenario A runs, table and report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rpo.systems.campaign import CampaignOptions, read_table, run_campaign
from rpo.systems.campaign.report import write_report

pytestmark = pytest.mark.fmu
SMOKE = Path(__file__).resolve().parent / "estimator_envelope_smoke.toml"


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("envelope") / "smoke"
    table, meta = read_table(run_campaign(SMOKE, CampaignOptions(out=out, workers=2, progress=False)))
    return out, table.to_pylist(), meta


def _vec(row: dict, name: str, n: int = 3) -> np.ndarray:
    return np.array([row[f"{name}[{i}]"] for i in range(1, n + 1)])


def test_conditions_in_the_table_follow_from_the_drawn_values(smoke):
    _, rows, _ = smoke
    assert [r["status"] for r in rows] == ["ok"] * 4, [r["reason"] for r in rows]
    for r in rows:
        # at t0 {C} = {H} and the target's attitude is the nominal q_TC = identity (scenario A)
        q0 = _vec(r, "estimator.q_TC0", 4)
        prior_att = np.degrees(2 * np.arccos(min(1.0, abs(q0[3]) / np.linalg.norm(q0))))
        truth_r_CT_C = -_vec(r, "dynamics.r_TC_H0")
        sun = _vec(r, "dynamics.sun_H0")
        sun_angle = np.degrees(np.arccos(np.dot(sun, [0.0, -1.0, 0.0]) / np.linalg.norm(sun)))  # boresight -Y_C
        np.testing.assert_allclose(
            [r["prior_att_err"], r["prior_pos_err"], r["sun_angle"], r["range"], r["tumble"]],
            [prior_att, np.linalg.norm(_vec(r, "estimator.r_CT_C0") - truth_r_CT_C), sun_angle,
             np.linalg.norm(truth_r_CT_C), np.degrees(np.linalg.norm(_vec(r, "dynamics.omega_IT_T0")))],
            rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose([r["prior_att_err"] for r in rows], [0.0, 30.0, 90.0, 150.0], atol=1e-6)


def test_nominal_run_converges_and_is_never_falsely_reliable(smoke):
    _, rows, _ = smoke
    nominal = rows[0]
    assert nominal["converged"] == 1.0 and nominal["passed"]
    assert nominal["att_err_final"] <= 2.0 and nominal["pos_err_final"] <= 0.2
    # images at 0 s and 5 s: the first initialises (unlabelled until confirmed), the second confirms it
    assert nominal["reliable_images"] == 1 and nominal["false_reliable"] == 0
    # the estimator's step time per image (wall time, so only its order is checked on a shared machine)
    assert all(0.0 < r["cycle_time"] < r["wall_time"] for r in rows)
    for r in rows:  # the table's pass flag is the convergence verdict
        assert r["passed"] == (r["converged"] == 1.0)


def test_report_has_the_envelope_section_and_figures(smoke):
    out, rows, _ = smoke
    text = write_report(out).read_text()
    k = sum(r["false_reliable"] for r in rows)
    n = sum(r["reliable_images"] for r in rows)
    assert f"**False-reliable rate: {k:.0f}/{n:.0f} = " in text
    assert "- `prior_att_err` [deg]: 0-25: 1/1" in text  # six bins over 0..150 deg, run 0 alone in the first
    for png in ("success_rate.png", "histograms.png", "scatter_att_err_final.png", "scatter_converged.png"):
        assert (out / "figures" / png).stat().st_size > 10_000 and f"figures/{png}" in text
    assert not (out / "figures" / "scatter_range.png").exists()  # a condition is an axis, not a metric plotted
