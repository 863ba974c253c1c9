"""Bad campaign files give one-line errors naming the entry and the value."""

from __future__ import annotations

import pytest

from rpo.systems.campaign.errors import CampaignError
from rpo.systems.campaign.execute import prepare
from rpo.systems.campaign.spec import parse_campaign, resolve

HEAD = '[campaign]\nsystem = "free_drift"\nruns = 4\nseed = 1\n'


@pytest.mark.parametrize("body, message", [
    ('[dispersions."dynamics.altitude_m"]\nkind = "uniform"\nlow = 5.0\nhigh = 1.0\n', "low = 5.0 must be < high = 1.0"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "normal"\nmean = 1.0\nstd = 0.0\n', "std must be > 0, got 0.0"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "normal"\nmean = 0.0\nstd = 1.0\nlow = 9.0\n',
     "lies more than 5 std from the mean"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "gaussian"\n', "unknown kind 'gaussian'"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "uniform"\nlow = 1.0\n', "(uniform) needs 'high'"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "uniform"\nlow = 1.0\nhigh = 2.0\nhihg = 3\n', "unknown key 'hihg'"),
    ('[dispersions."dynamics.q_TH0"]\nkind = "attitude"\nnominal = [0, 0, 0, 1]\nhalf_angle = 4.0\n',
     "half_angle must be in (0, pi] rad, got 4.0"),
    ('[dispersions."dynamics.q_TH0"]\nkind = "attitude"\nnominal = [0, 0, 1]\nhalf_angle = 1.0\n',
     "nominal must have 4 elements, got 3"),
    ('[dispersions."dynamics.r_TC_H0"]\nkind = "ball"\ncenter = [0, 18, 0]\nradius = -1.0\n', "radius must be > 0"),
    ('[dispersions."dynamics.r_TC_H0"]\nkind = "list"\nvalues = [[0, 18, 0], [1, 2]]\n', "values have different sizes"),
    ('[metrics.final]\ncolumn = "dynamics.r_TC_H"\nreduce = "median"\n', "reduce must be one of"),
    ('[metrics.final]\ncolumn = "dynamics.r_TC_H"\n[criteria]\nfinall = { max = 1.0 }\n', "no metric named 'finall'"),
    ('[metrics.final]\ncolumn = "dynamics.r_TC_H"\n[criteria]\nfinal = { min = 2.0, max = 1.0 }\n',
     "min = 2.0 > max = 1.0"),
    ('[extra]\n', "unknown section [extra]"),
])
def test_bad_file_is_one_line_error(body, message):
    with pytest.raises(CampaignError) as err:
        parse_campaign(HEAD + body)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("head, message", [
    ('[campaign]\nsystem = "free_drift"\nseed = 1\n', "needs runs = N"),
    ('[campaign]\nsystem = "free_drift"\nruns = 0\n', "runs must be an integer >= 1, got 0"),
    ('[campaign]\nsystem = "free_drift"\nruns = 2\nseed = -3\n', "seed must be an integer >= 0, got -3"),
    ('[campaign]\nsystem = "free_drift"\nruns = 2\nsampling = "sobol"\n', "sampling must be 'random' or 'lhs'"),
    ('[campaign]\nruns = 2\n', "needs system ="),
    ('[campaign\n', "not valid TOML"),
])
def test_bad_head_is_one_line_error(head, message):
    with pytest.raises(CampaignError, match=None) as err:
        parse_campaign(head)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.fmu
@pytest.mark.parametrize("body, message", [
    ('[dispersions."dynamics.altitud_m"]\nkind = "uniform"\nlow = 1.0\nhigh = 2.0\n',
     "dynamics has no variable 'altitud_m'"),
    ('[dispersions."dynamic.altitude_m"]\nkind = "uniform"\nlow = 1.0\nhigh = 2.0\n', "no component 'dynamic'"),
    ('[dispersions."dynamics.r_TC_H"]\nkind = "ball"\ncenter = [0, 18, 0]\nradius = 1.0\n',
     "dynamics.r_TC_H is an output, it cannot be set"),
    ('[dispersions."dynamics.r_TC_H0"]\nkind = "ball"\ncenter = [0, 18]\nradius = 1.0\n',
     "(ball) gives 2 value(s), dynamics.r_TC_H0 has 3"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "attitude"\n', "(attitude) gives 4 value(s), dynamics.altitude_m has 1"),
    ('[dispersions."dynamics.altitude_m"]\nkind = "seed"\n', "(seed) needs an Integer variable"),
    ('[dispersions."dynamics.j2_on"]\nkind = "uniform"\nlow = 0.0\nhigh = 1.0\n', "needs a Real variable"),
    ('[metrics.m]\ncolumn = "dynamics.r_TC_X"\n', "[metrics.m]: dynamics has no variable 'r_TC_X'"),
    ('[campaign.set]\n"dynamics.altitude" = 1.0\n', "[campaign.set]: dynamics has no variable 'altitude'"),
])
def test_unknown_parameters_and_wrong_sizes_against_the_fmus(body, message, fmu_variables):
    with pytest.raises(CampaignError) as err:
        resolve(parse_campaign(HEAD + body), fmu_variables)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.fmu
def test_prepare_checks_the_file_against_the_built_fmus(write_campaign, tiny):
    path = write_campaign(HEAD + '[dispersions."dynamics.r_TC_H0"]\nkind = "ball"\ncenter = [0, 18]\nradius = 1.0\n')
    with pytest.raises(CampaignError, match=r"gives 2 value\(s\), dynamics.r_TC_H0 has 3$"):
        prepare(path)
