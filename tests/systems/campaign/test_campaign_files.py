"""The shipped campaigns parse, name only parameters their FMUs have, and hold their promises."""

from __future__ import annotations

import numpy as np
import pytest

from rpo.systems.campaign.metrics import evaluate
from rpo.systems.campaign.shipped import campaign_file, shipped_campaigns
from rpo.systems.campaign.spec import Metric, load_campaign, parse_campaign, resolve
from rpo.systems.errors import RpoError
from rpo.systems.structure import variables

SHIPPED = ("proximity_dispersions", "estimator_envelope")


def test_both_campaigns_are_shipped_by_name():
    assert set(SHIPPED) <= set(shipped_campaigns())
    for name in SHIPPED:
        assert campaign_file(name).is_file() and campaign_file(name).name == f"{name}.toml"


@pytest.mark.fmu
@pytest.mark.parametrize("name", SHIPPED)
def test_every_dispersed_parameter_and_metric_exists_in_the_fmus(name, shipped):
    campaign = load_campaign(campaign_file(name))
    structure = shipped(campaign.system)
    resolved = resolve(campaign, {c.name: variables(c.fmu) for c in structure.components})
    assert resolved.columns and all(d.columns for d in resolved.dispersions)
    assert campaign.runs >= 200 and campaign.report  # summary metrics need the scenario report
    assert campaign.criteria


def test_proximity_dispersions_cover_the_issue_list():
    targets = {d.target for d in load_campaign(campaign_file("proximity_dispersions")).dispersions}
    assert {"dynamics.r_TC_H0", "dynamics.v_TC_H0", "dynamics.q_CT0", "dynamics.sun_H0", "dynamics.omega_IT_T0",
            "camera.seed", "estimator.seed", "dynamics.gyro_seed"} <= targets
    assert {f"dynamics.thrust_scale[{i}]" for i in (1, 2, 3)} <= targets


def test_estimator_envelope_geometry_is_issue_11s():
    """Range 6-40 m on the boresight, prior position within 3 m of the truth, the pairs coupled."""
    c = load_campaign(campaign_file("estimator_envelope"))
    d = {x.target: x for x in c.dispersions}
    truth = np.array(d["dynamics.r_TC_H0"].args["values"])
    prior = np.array(d["estimator.r_CT_C0"].args["values"])
    assert len(truth) == len(prior) == c.runs  # run i takes entry i of both lists
    np.testing.assert_array_equal(truth[:, [0, 2]], 0.0)
    assert truth[:, 1].min() >= 6.0 and truth[:, 1].max() <= 40.0
    assert truth[:, 1].max() - truth[:, 1].min() > 30.0  # the whole range is used
    error = np.linalg.norm(prior + truth, axis=1)  # r_CT_C = -r_TC_H at t0 ({C} = {T} = {H})
    assert error.max() <= 3.0 + 1e-3 * np.sqrt(3)  # 1 mm rounding per element
    assert error.max() > 2.5
    assert d["estimator.q_TC0"].kind == "attitude" and "half_angle" not in d["estimator.q_TC0"].args
    sun = d["dynamics.sun_H0"].args  # a 160 deg cap about +Y_H: 20 deg about the boresight -Y_H excluded
    assert sun["axis"] == [0.0, 1.0, 0.0] and np.degrees(sun["half_angle"]) == pytest.approx(160.0)
    assert d["dynamics.omega_IT_T0"].args["radius"] == pytest.approx(np.radians(10.0))


def test_a_summary_list_element_is_a_metric():
    summary = {"position_error_max_abs_T": [0.5, 1.2, 1.9]}
    key = next(iter(summary))
    values = evaluate([Metric("err_z", summary=key, item=2), Metric("err_whole", summary=key)],
                      None, np.zeros(1), summary)
    assert values["err_z"] == 1.9 and np.isnan(values["err_whole"])
    assert np.isnan(evaluate([Metric("m", summary=key, item=3)], None, np.zeros(1), summary)["m"])


def test_a_bad_item_is_one_line():
    text = '[campaign]\nsystem = "free_drift"\nruns = 2\n[metrics.a]\ncolumn = "dynamics.r_TC_H"\nitem = 1\n'
    with pytest.raises(RpoError, match=r"\[metrics.a\] item must be an integer >= 0 picking an element"):
        parse_campaign(text)
