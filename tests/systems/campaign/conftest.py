"""Campaign fixtures: the tiny free-drift campaign, checked against the built FMUs."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

TINY = Path(__file__).resolve().parent / "free_drift_tiny.toml"


@pytest.fixture(scope="session")
def tiny():
    """``(campaign, fmu_dir)`` of free_drift_tiny.toml (FMUs built once if stale)."""
    from rpo.systems.campaign.execute import prepare

    return prepare(TINY)


@pytest.fixture(scope="session")
def fmu_variables(tiny):
    """FMI variables of free_drift's components, by component name (for ``spec.resolve``)."""
    from rpo.systems.api import load_system
    from rpo.systems.structure import variables

    structure = load_system("free_drift", fmu_dir=tiny[1], build=False)
    return {c.name: variables(c.fmu) for c in structure.components}


@pytest.fixture()
def write_campaign(tmp_path):
    """``write_campaign(text) -> path``: a campaign file in a temp folder."""
    def write(text: str, name: str = "c.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path
    return write
