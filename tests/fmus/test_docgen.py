"""The per-FMU docs pages are current with the block declarations."""

from __future__ import annotations

from rpo.fmus.docgen import DOCS, fmu_classes, page


def test_every_fmu_page_is_current():
    pages = fmu_classes()
    assert {cls.__name__ for _, cls in pages} >= {"RpoDynamics", "RpoCamera", "RpoEstimator", "RpoController"}
    for script, cls in pages:
        path = DOCS / f"{cls.__name__}.md"
        assert path.is_file(), f"{path} missing: run python -m rpo.fmus.docgen"
        assert path.read_text() == page(script, cls), f"{path} is stale: run python -m rpo.fmus.docgen"
