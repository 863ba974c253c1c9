"""Fixtures for system-level runs: the project's FMUs built into build/fmus once."""

from __future__ import annotations

import pytest

from rpo.systems.cli import ensure_fmus_built
from rpo.systems.library import SYSTEMS
from rpo.systems.ssp import read_system


@pytest.fixture(scope="session")
def shipped():
    """Load a shipped system by name, with its FMUs built (and rebuilt if stale)."""
    def load(name: str):
        structure = read_system(SYSTEMS / f"{name}.ssd")
        ensure_fmus_built(structure)
        return structure
    return load
