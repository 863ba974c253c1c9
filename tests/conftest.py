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
    from rpo.fmus.build import build_fmu

    return build_fmu(FIXTURES / "rpo_testramp_fmu.py", fmu_dir)


@pytest.fixture(scope="session")
def init_error():
    """``init_error(fmu, **params)``: the message a built FMU gives for bad parameters.

    Runs the FMU alone for one step in the project's master (which always
    terminates and frees it) and returns the FmuStepError text, or "" if it ran.
    """
    from rpo.systems.errors import FmuStepError
    from rpo.systems.master.options import RunOptions
    from rpo.systems.master.run import simulate_system
    from rpo.systems.structure import SystemStructure

    def run(fmu, **params) -> str:
        s = SystemStructure("init_error", base_step=0.1)
        s.add("fmu", fmu, 0.1, **params)
        try:
            simulate_system(s, RunOptions(stop_time=0.1))
        except FmuStepError as exc:
            return str(exc)
        return ""
    return run


@pytest.fixture(scope="session")
def project_fmus() -> None:
    """The project's FMUs in build/fmus, built (or rebuilt when stale) once.

    The builders in ``rpo.systems.library`` check their connections against
    the FMUs' model descriptions, so tests that call them need the FMUs even
    on a fresh clone, whatever order the tests run in.
    """
    from rpo.systems.cli import ensure_fmus_built
    from rpo.systems.library import SYSTEMS
    from rpo.systems.ssp import read_system

    ensure_fmus_built(read_system(SYSTEMS / "proximity.ssd"))
