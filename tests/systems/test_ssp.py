"""SSP files: round trip, what libcosim needs, safe parsing, clear errors."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.ssp import read_system, write_ssd, write_ssp
from rpo.systems.structure import SystemStructure

pytestmark = pytest.mark.fmu


def make(ramp_fmu) -> SystemStructure:
    s = SystemStructure("two_rate", base_step=0.1, stop_time=1.0)
    s.add("fast", ramp_fmu, 0.1, k=2.0, label_in="hi")
    s.add("slow", ramp_fmu, 0.5, **{"v_in[2]": 3.0})
    s.connect("fast.y", "slow.x_in")
    s.connect("slow.v_out", "fast.v_in")
    s.initialization_order = ["slow", "fast"]
    s.stepping_order = ["slow", "fast"]
    return s


def test_round_trip_keeps_everything(ramp_fmu, tmp_path):
    s = make(ramp_fmu)
    back = read_system(write_ssd(s, tmp_path / "sys" / "two_rate.ssd"))
    assert back.base_step == 0.1 and back.stop_time == 1.0 and back.name == "two_rate"
    assert [(c.name, c.step, c.fmu.resolve()) for c in back.components] == \
        [(c.name, c.step, c.fmu.resolve()) for c in s.components]
    assert back.component("fast").params == {"k": 2.0, "label_in": "hi"}
    assert back.connections == s.connections
    assert back.initialization_order == ["slow", "fast"]
    assert back.stepping_order == ["slow", "fast"]


def test_written_file_uses_libcosim_prefixes_and_annotations(ramp_fmu, tmp_path):
    text = write_ssd(make(ramp_fmu), tmp_path / "s.ssd").read_text()
    for literal in ('<ssd:SystemStructureDescription', '<ssc:Annotation type="com.opensimulationplatform">',
                    '<osp:StepSizeHint value="0.5"/>', '<osp:FixedStepAlgorithm baseStepSize="0.1"/>',
                    '<ssd:Connector name="y" kind="output">', '<ssv:Real value="2.0"/>',
                    '<ssv:String value="hi"/>'):
        assert literal in text


def test_ssp_zip_runs_like_the_ssd(ramp_fmu, tmp_path):
    s = make(ramp_fmu)
    ssp = write_ssp(s, tmp_path / "two_rate.ssp")
    assert {"SystemStructure.ssd", "resources/RpoTestRamp.fmu"} <= set(zipfile.ZipFile(ssp).namelist())
    a = simulate_system(s, RunOptions(stop_time=1.0)).samples
    b = simulate_system(read_system(ssp), RunOptions(stop_time=1.0)).samples
    np.testing.assert_array_equal(a["fast.v_out[2]"], b["fast.v_out[2]"])
    np.testing.assert_array_equal(a["slow.y"], b["slow.y"])


def test_same_system_in_libcosim(ramp_fmu, tmp_path):
    pytest.importorskip("libcosimpy")
    from rpo.systems.libcosim_run import run_libcosim

    s = SystemStructure("open", base_step=0.1)
    s.add("a", ramp_fmu, 0.1, k=1.0)
    s.add("b", ramp_fmu, 0.5, k=10.0)
    write_ssd(s, tmp_path / "SystemStructure.ssd")
    ours = simulate_system(s, RunOptions(stop_time=1.0)).samples
    theirs = run_libcosim(tmp_path / "SystemStructure.ssd", 1.0, 0.1, ["a.y", "b.y"])
    # unconnected: identical ramps; libcosim shows a slow output at the end of its step
    np.testing.assert_allclose(theirs["a.y"], ours["a.y"][1:])
    on_grid = np.isclose(np.mod(theirs["time"] + 1e-9, 0.5), 0.0, atol=1e-6)
    np.testing.assert_allclose(theirs["b.y"][on_grid], [10.0, 20.0])


@pytest.mark.parametrize("text, expected", [
    ("<not xml", "malformed XML"),
    ('<?xml version="1.0"?><foo/>', "not ssd:SystemStructureDescription"),
    ('<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" name="x" version="1.0"><ssd:System name="x"/></ssd:SystemStructureDescription>',
     "no ssd:DefaultExperiment"),
])
def test_malformed_files_give_one_line(tmp_path, text, expected):
    path = tmp_path / "bad.ssd"
    path.write_text(text)
    with pytest.raises(SystemStructureError, match=expected):
        read_system(path)


def test_external_entities_are_not_resolved(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET")
    path = tmp_path / "xxe.ssd"
    path.write_text(f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file://{secret}">]>'
                    '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
                    'name="&x;" version="1.0"><ssd:System name="&x;"/></ssd:SystemStructureDescription>')
    with pytest.raises(SystemStructureError) as info:
        read_system(path)
    assert "TOPSECRET" not in str(info.value)
