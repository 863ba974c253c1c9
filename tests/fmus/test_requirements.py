"""Per-FMU requirements: what each FMU imports, pinned; each FMU runs with only those.

The fresh-venv test installs each distinct requirement set into a new venv
(no system site-packages, so neither FMPy nor this project) and runs the FMU
there through a stdlib-only ctypes host. pip takes ~25 s (numpy, scipy) to
~45 s (the renderer's set) per venv here, so it runs only when
``RPO_FRESH_VENV=1`` (``.ci/run`` sets it in its extra steps).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from rpo.fmus.build import FMU_DIR, build_fmu
from rpo.fmus.requirements import RequirementError, imported_modules, requirements

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
HEAVY = {"numba", "opencv-python-headless", "trimesh", "embreex", "filterpy"}


def _names(reqs: list[str]) -> set[str]:
    return {r.split("==")[0] for r in reqs}


@pytest.mark.parametrize("script, expected", [
    ("rpo_dynamics_fmu.py", {"numpy", "scipy", "pythonfmu", "numba"}),  # the compiled RK4 step (issue 13)
    ("rpo_controller_fmu.py", {"numpy", "pythonfmu", "numba"}),  # the compiled law, no scipy (issue 13)
    # pybase64: the image codec's fast base64; pykdtree: ICP's nearest points (issue 13)
    ("rpo_camera_fmu.py", {"numpy", "scipy", "pythonfmu", "numba", "embreex", "trimesh", "opencv-python-headless",
                           "pybase64"}),
    ("rpo_estimator_fmu.py", {"numpy", "scipy", "pythonfmu", "filterpy", "trimesh", "embreex",
                              "opencv-python-headless", "pybase64", "pykdtree"}),
])
def test_requirements_are_what_the_fmu_imports(script, expected):
    reqs = requirements(FMU_DIR / script)
    assert _names(reqs) == expected
    for req in reqs:  # pinned to the versions this build runs with
        name, version = req.split("==")
        assert metadata.version(name) == version


def test_imports_inside_functions_and_user_modules_count(tmp_path):
    helper = tmp_path / "my_helper.py"
    helper.write_text("def f():\n    import lxml.etree\n")
    script = tmp_path / "rpo_x_fmu.py"
    script.write_text("import math\nfrom rpo.blocks.frames import dcm\nimport my_helper\n")
    found = imported_modules(script, {"my_helper": helper})
    assert "lxml.etree" in found  # lazy import in a bundled user module
    assert "scipy.spatial.transform" in found  # through rpo.blocks.frames
    assert _names(requirements(script, [helper])) == {"lxml", "numpy", "scipy"}


def test_a_module_that_is_not_installed_is_one_line(tmp_path):
    script = tmp_path / "rpo_y_fmu.py"
    script.write_text("import no_such_distribution_here\n")
    with pytest.raises(RequirementError, match=r"^rpo_y_fmu\.py imports modules that are not installed: "
                                               r"\['no_such_distribution_here'\]$"):
        requirements(script)


@pytest.mark.fmu
def test_built_fmu_ships_its_requirements(fmu_dir):
    fmu = build_fmu(FMU_DIR / "rpo_controller_fmu.py", fmu_dir)
    text = zipfile.ZipFile(fmu).read("resources/requirements.txt").decode()
    assert text.split() == requirements(FMU_DIR / "rpo_controller_fmu.py")
    assert _names(text.split()) & HEAVY == {"numba"}  # the compiled law only (issue 13), no vision stack


# -- each FMU in a fresh venv holding only its requirements ------------------------
CASES = {  # FMU script: (steps, step [s], Real outputs read)
    "rpo_dynamics_fmu.py": (20, 0.1, ["r_TC_H[1]", "r_TC_H[2]", "q_TC[4]"]),
    "rpo_controller_fmu.py": (20, 0.1, ["F_C[1]", "T_C[3]"]),
    "rpo_camera_fmu.py": (1, 5.0, ["t_capture"]),
    "rpo_estimator_fmu.py": (5, 0.2, ["r_CT_C_est[2]", "P_diag[1]"]),
}


@pytest.fixture(scope="module")
def venvs(tmp_path_factory):
    """``venvs(requirements) -> python``: one venv per distinct requirement set, made once."""
    made: dict[tuple, Path] = {}
    root = tmp_path_factory.mktemp("venvs")

    def python_for(reqs: list[str]) -> Path:
        key = tuple(reqs)
        if key not in made:
            env = root / f"venv{len(made)}"
            subprocess.run([sys.executable, "-m", "venv", str(env)], check=True)
            subprocess.run([str(env / "bin" / "python"), "-m", "pip", "install", "-q", *reqs],
                           check=True, capture_output=True, timeout=600)
            made[key] = env / "bin" / "python"
        return made[key]
    return python_for


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.skipif(os.environ.get("RPO_FRESH_VENV") != "1", reason="slow (pip installs): set RPO_FRESH_VENV=1")
@pytest.mark.parametrize("script", list(CASES))
def test_fmu_runs_in_a_venv_with_only_its_requirements(script, venvs, fmu_dir, tmp_path):
    from fmpy import simulate_fmu

    fmu = build_fmu(FMU_DIR / script, fmu_dir)
    reqs = zipfile.ZipFile(fmu).read("resources/requirements.txt").decode().split()
    python = venvs(reqs)
    host = shutil.copy(FIXTURES / "fmi_ctypes_host.py", tmp_path)  # not beside the project's fixtures
    steps, h, names = CASES[script]
    proc = subprocess.run([str(python), host, str(fmu), str(steps), str(h), *names], capture_output=True,
                          text=True, timeout=600, cwd=tmp_path, env={**os.environ, "PYTHONPATH": ""})
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = json.loads(proc.stdout)
    assert not any(str(Path(sys.prefix)) in p for p in run["sys_path"])  # not this project's venv
    assert not set(run["modules"]) & {"fmpy", "cv2", "numba", "trimesh", "embreex", "filterpy"} - \
        {m for r in reqs for m in _modules_of(r.split("==")[0])}
    # the same numbers as FMPy in the project's environment
    ref = simulate_fmu(str(fmu), start_time=0.0, stop_time=steps * h, step_size=h, output_interval=h,
                       output=names)
    rows = np.array(run["rows"])
    np.testing.assert_allclose(rows[:, 0], ref["time"], atol=1e-9)
    for i, name in enumerate(names):
        np.testing.assert_allclose(rows[:, i + 1], ref[name], rtol=0, atol=1e-12, err_msg=name)


def _modules_of(distribution: str) -> set[str]:
    """Top-level modules a distribution provides (``opencv-python-headless`` -> ``cv2``)."""
    return {top for top, dists in metadata.packages_distributions().items() if distribution in dists}


def test_host_fixture_reads_no_project_code():
    # the host must work where only the FMU's requirements are installed
    source = (FIXTURES / "fmi_ctypes_host.py").read_text()
    imports = {line.split()[1].split(".")[0] for line in source.splitlines()
               if line.startswith(("import ", "from "))}
    assert imports <= set(sys.stdlib_module_names) | {"__future__"}, textwrap.shorten(str(imports), 200)
