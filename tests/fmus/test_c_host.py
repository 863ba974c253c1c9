"""A project FMU runs in a non-Python FMI host (docs/examples/fmi_host.c) and agrees with FMPy."""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from rpo.fmus.build import FMU_DIR, REPO, build_fmu

pytestmark = pytest.mark.fmu


def libpython() -> Path | None:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    return lib if lib.is_file() else None


@pytest.mark.skipif(shutil.which("cc") is None or libpython() is None, reason="needs a C compiler and a shared libpython")
def test_dynamics_fmu_in_a_c_host_matches_fmpy(tmp_path, fmu_dir):
    fmu = build_fmu(FMU_DIR / "rpo_dynamics_fmu.py", fmu_dir)
    host = tmp_path / "fmi_host"
    subprocess.run(["cc", "-O2", "-o", str(host), str(REPO / "docs" / "examples" / "fmi_host.c"), "-ldl"], check=True)
    unzipped = tmp_path / "fmu"
    zipfile.ZipFile(fmu).extractall(unzipped)
    md = read_model_description(str(fmu))
    vr = next(v.valueReference for v in md.modelVariables if v.name == "r_TC_H[1]")
    env = dict(os.environ, LD_PRELOAD=str(libpython()), PYTHONHOME=sys.base_prefix,
               PYTHONPATH=os.pathsep.join(site.getsitepackages()))
    binary = unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    proc = subprocess.run([str(host), str(binary), md.guid, (unzipped / "resources").as_uri(), "100", "0.1", str(vr)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    c_host = np.loadtxt(proc.stdout.splitlines())
    ref = simulate_fmu(str(fmu), stop_time=10.0, step_size=0.1, output_interval=0.1, output=["r_TC_H[1]"])
    np.testing.assert_allclose(c_host[:, 0], ref["time"][1:], atol=1e-9)
    np.testing.assert_allclose(c_host[:, 1], ref["r_TC_H[1]"][1:], rtol=0, atol=1e-12)
    assert np.ptp(c_host[:, 1]) > 0  # the chaser moved radially: a real trajectory, not a constant
