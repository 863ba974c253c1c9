"""The committed system files are exactly what ``rpo.systems.library`` writes."""

from __future__ import annotations

import pytest

from rpo.systems.library import BUILDERS, SYSTEMS
from rpo.systems.ssp import read_system


@pytest.mark.usefixtures("project_fmus")
@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_committed_ssd_matches_its_builder(name):
    built = BUILDERS[name]()
    committed = read_system(SYSTEMS / f"{name}.ssd")
    assert committed.base_step == built.base_step and committed.stop_time == built.stop_time
    assert [(c.name, c.step, c.fmu.resolve()) for c in committed.components] == \
        [(c.name, c.step, c.fmu.resolve()) for c in built.components]
    for a, b in zip(committed.components, built.components):
        assert a.params == b.params, f"{name}.ssd is stale: run python -m rpo.systems.library"
    assert committed.connections == built.connections
