"""The Python API (``rpo.run`` and friends): what a user scripting the master relies on."""

from __future__ import annotations

import sys
import zipfile

import numpy as np
import pytest
from fmpy.util import read_csv

import rpo
from rpo.systems.api import MissingDependencyError, shipped_systems
from rpo.systems.errors import SystemStructureError
from rpo.systems.structure import SystemStructure

RECORD = [f"dynamics.r_TC_H[{i}]" for i in (1, 2, 3)]


def test_shipped_systems_are_found_by_name():
    assert {"proximity", "truth_loop", "free_drift", "motion_estimation"} <= set(shipped_systems())


def test_load_system_points_shipped_fmus_to_the_fmu_folder(tmp_path):
    s = rpo.load_system("truth_loop", fmu_dir=tmp_path, build=False)
    assert [c.fmu for c in s.components] == [tmp_path / "RpoDynamics.fmu", tmp_path / "RpoController.fmu"]
    assert s.component("controller").params["m_C"] == 3.59


def test_load_system_leaves_other_fmus_and_the_given_structure_alone(ramp_fmu, tmp_path):
    s = SystemStructure("mine", base_step=0.1, stop_time=1.0)
    s.add("a", ramp_fmu, 0.1)
    loaded = rpo.load_system(s, fmu_dir=tmp_path)
    loaded.set("a.k", 4.0)
    assert loaded.component("a").fmu == ramp_fmu
    assert s.component("a").params == {}


def test_unknown_system_names_the_shipped_ones():
    with pytest.raises(SystemStructureError, match="no system file or shipped system named 'nope'.*proximity"):
        rpo.load_system("nope", build=False)


@pytest.mark.fmu
def test_run_applies_set_and_returns_samples(ramp_fmu):
    s = SystemStructure("ramps", base_step=0.1, stop_time=1.0)
    s.add("a", ramp_fmu, 0.1)
    result = rpo.run(s, set={"a.k": 3.0, "a.v_in": [1.0, 2.0]}, record=["a.y", "a.v_out"])
    assert result.samples["a.y"][-1] == pytest.approx(30.0)  # 10 steps of k = 3
    np.testing.assert_array_equal(result.column("a.v_out")[-1], [1.0, 2.0])  # the vector set element-wise
    assert result.column("a.v_out").shape == (11, 2)
    assert result.sim_time == pytest.approx(1.0) and result.summary["simulated_time"] == pytest.approx(1.0)
    assert result.csv_path is None
    assert "k" not in s.component("a").params  # the caller's structure is not changed


@pytest.mark.fmu
def test_run_with_out_streams_the_csv_and_returns_the_report_summary(shipped, tmp_path):
    shipped("free_drift")
    result = rpo.run("free_drift", stop_time=10.0, out=tmp_path, record=RECORD)
    back = read_csv(tmp_path / "results.csv")
    np.testing.assert_array_equal(back["dynamics.r_TC_H[2]"], result.samples["dynamics.r_TC_H[2]"])
    drift = np.linalg.norm(result.column("dynamics.r_TC_H")[-1] - result.column("dynamics.r_TC_H")[0])
    assert result.summary["drift"] == pytest.approx(drift) and result.summary_units["drift"] == "m"
    assert (tmp_path / "summary.json").is_file() and result.csv_path == tmp_path / "results.csv"


@pytest.mark.fmu
def test_unknown_run_option_is_one_clear_error(shipped):
    shipped("free_drift")
    with pytest.raises(SystemStructureError, match=r"unknown run option\(s\) \['stop'\]"):
        rpo.run("free_drift", stop=10.0)


def test_to_dataframe_without_pandas_says_so(monkeypatch):
    result = rpo.Result("x", np.zeros(2, dtype=[("time", float), ("a.y", float)]))
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(MissingDependencyError, match="needs pandas"):
        result.to_dataframe()
    with pytest.raises(KeyError, match="'a.z' is not recorded"):
        result.column("a.z")


@pytest.mark.fmu
def test_exported_ssp_runs_alike_here_and_in_libcosim(shipped, tmp_path):
    pytest.importorskip("libcosimpy")
    from rpo.systems.libcosim_run import run_libcosim

    shipped("free_drift")
    ssp = rpo.export("free_drift", tmp_path / "free_drift.ssp", set={"dynamics.r_TC_H0": [0.0, 20.0, 0.0]})
    names = zipfile.ZipFile(ssp).namelist()
    assert set(names) == {"SystemStructure.ssd", "resources/RpoDynamics.fmu"}
    assert 'source="resources/RpoDynamics.fmu"' in zipfile.ZipFile(ssp).read("SystemStructure.ssd").decode()
    ours = rpo.run(ssp, stop_time=20.0, record=RECORD, report=False).samples
    theirs = run_libcosim(ssp, 20.0, 0.1, RECORD)
    assert ours["dynamics.r_TC_H[2]"][0] == 20.0  # the baked-in release point
    # one FMU, no connections: the same doSteps in both masters, so round-off only
    for name in RECORD:
        np.testing.assert_allclose(theirs[name], ours[name][1:], rtol=0, atol=1e-9)


def test_export_wants_an_ssp_name(tmp_path):
    with pytest.raises(SystemStructureError, match="export writes an .ssp archive, got 'x.ssd'"):
        rpo.export("free_drift", tmp_path / "x.ssd")


@pytest.mark.fmu
def test_rpo_export_command_writes_the_archive(shipped, tmp_path):
    import subprocess

    shipped("free_drift")
    cmd = [sys.executable, "-m", "rpo.systems.cli", "export", "free_drift", "--out", str(tmp_path / "fd.ssp")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "resources/RpoDynamics.fmu" in zipfile.ZipFile(tmp_path / "fd.ssp").namelist()
    bad = subprocess.run(cmd[:4] + ["nope", "--out", str(tmp_path / "x.ssp")], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "rpo: error: load_system: no system file or shipped system named 'nope'" in bad.stderr
