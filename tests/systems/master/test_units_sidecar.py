"""``results.units.json`` beside ``results.csv``: one unit per column, from the FMUs."""

from __future__ import annotations

import json

from fmpy.util import read_csv

from rpo.systems.master.options import RunOptions
from rpo.systems.master.run import simulate_system
from rpo.systems.structure import SystemStructure


def test_sidecar_has_every_csv_column_with_its_fmu_unit(ramp_fmu, tmp_path):
    s = SystemStructure("units", base_step=0.1, stop_time=0.3)
    s.add("a", ramp_fmu, 0.1, fail_at=1e300)
    simulate_system(s, RunOptions(out_dir=tmp_path, progress=False))
    units = json.loads((tmp_path / "results.units.json").read_text())
    columns = list(read_csv(str(tmp_path / "results.csv")).dtype.names)
    assert list(units) == columns  # same columns, same order
    assert units["time"] == "s"
    assert units["a.y"] == "1" and units["a.v_out[2]"] == "1"  # the ramp declares "1"
    assert units["a.n_steps"] is None  # an Integer: FMI 2.0 gives it no unit


def test_sidecar_of_a_closed_loop_names_physical_units(shipped, tmp_path):
    s = shipped("truth_loop")
    simulate_system(s, RunOptions(stop_time=0.2, out_dir=tmp_path, progress=False,
                                  record=["dynamics.r_TC_H", "dynamics.omega_gyro_C", "controller.T_C"]))
    units = json.loads((tmp_path / "results.units.json").read_text())
    assert units == {"time": "s", **{f"dynamics.r_TC_H[{i}]": "m" for i in (1, 2, 3)},
                     **{f"dynamics.omega_gyro_C[{i}]": "rad/s" for i in (1, 2, 3)},
                     **{f"controller.T_C[{i}]": "N m" for i in (1, 2, 3)}}


def test_no_folder_no_sidecar(ramp_fmu, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = SystemStructure("units", base_step=0.1, stop_time=0.2)
    s.add("a", ramp_fmu, 0.1)
    simulate_system(s, RunOptions(progress=False))
    assert not list(tmp_path.rglob("results.units.json"))
