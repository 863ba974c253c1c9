"""Shared fixtures: built FMUs are session-scoped (a build takes ~1 s each)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: threads only slow them down
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path.home() / ".cache" / "rpo-cosim" / "numba"))

REPO = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def ramp_fmu(fmu_dir) -> Path:
    """The master's test FMU (tests/fixtures/rpo_testramp_fmu.py), built once."""
    from fmus.build import build_fmu

    return build_fmu(FIXTURES / "rpo_testramp_fmu.py", fmu_dir)
