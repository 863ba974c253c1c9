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


@pytest.fixture(scope="session")
def make_replay_folder():
    """``make(folder, times=(0, 5, 10), rig=StereoRig(64, 48), truth=True) -> pairs``: a small replay folder.

    Random 8-bit pairs as PNG, ``index.csv`` (with the r_CT_C and q_TC truth
    columns, ``r_CT_C[1] = 0.1 k`` for frame k) and the rig's ideal
    ``calibration.yaml`` (the format of ``docs/images.md``).
    """
    import csv

    import cv2
    import numpy as np

    from rpo.blocks.scene.calibration import StereoCalibration, write_calibration
    from rpo.blocks.scene.rig import StereoRig

    header = ["frame", "t_capture", "left", "right", "r_CT_C[1]", "r_CT_C[2]", "r_CT_C[3]",
              "q_TC[1]", "q_TC[2]", "q_TC[3]", "q_TC[4]"]

    def make(folder: Path, times=(0.0, 5.0, 10.0), rig=StereoRig(64, 48, 35.0, 0.4), truth: bool = True) -> list:
        rng = np.random.default_rng(1)
        (folder / "left").mkdir(parents=True)
        (folder / "right").mkdir()
        rows, pairs = [], []
        for k, t in enumerate(times, start=1):
            pair = [rng.integers(0, 256, (rig.height, rig.width), dtype=np.uint8) for _ in range(2)]
            for side, img in zip(("left", "right"), pair):
                cv2.imwrite(str(folder / side / f"{k:06d}.png"), img)
            pairs.append(pair)
            row = [k, repr(t), f"left/{k:06d}.png", f"right/{k:06d}.png"]
            rows.append(row + ([0.1 * k, -18.0, 0.0, 0.0, 0.0, 0.0, 1.0] if truth else []))
        with open(folder / "index.csv", "w", newline="") as f:
            csv.writer(f).writerows([header if truth else header[:4], *rows])
        write_calibration(StereoCalibration.ideal(rig), folder / "calibration.yaml")
        return pairs
    return make
