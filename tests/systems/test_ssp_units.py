"""Units in system files: ssc:Real unit on connectors, ssd:Units from the FMUs, libcosim reads them."""

from __future__ import annotations

import pytest
from fmpy import read_model_description
from lxml import etree

from rpo.systems.library import SYSTEMS
from rpo.systems.ssp import read_system
from rpo.systems.ssp.write import write_ssd
from rpo.systems.ssp.xml import NS, q
from rpo.systems.structure import variables


def _connector_units(root) -> dict[tuple[str, str], str | None]:
    return {(comp.get("name"), con.get("name")): con[0].get("unit")
            for comp in root.iterfind(".//ssd:Component", NS) for con in comp.iterfind("ssd:Connectors/ssd:Connector", NS)}


@pytest.mark.parametrize("name", ["proximity", "truth_loop", "motion_estimation"])
def test_committed_connectors_carry_the_fmu_units(shipped, name):
    structure = shipped(name)  # FMUs built: their model descriptions are the reference
    root = etree.parse(str(SYSTEMS / f"{name}.ssd")).getroot()
    fmus = {c.name: variables(c.fmu) for c in structure.components}
    units = _connector_units(root)
    assert units
    for (comp, var), unit in units.items():
        v = fmus[comp][var]
        assert unit == (v.unit if v.type == "Real" else None), f"{name}.ssd {comp}.{var}: run python -m rpo.systems.library"
    assert units[("dynamics", "r_CT_C[1]")] == "m" and units[("dynamics", "omega_gyro_C[3]")] == "rad/s"


def test_units_are_defined_once_with_the_fmus_exponents(shipped, tmp_path):
    structure = shipped("truth_loop")
    path = write_ssd(structure, tmp_path / "truth_loop.ssd")
    root = etree.parse(str(path)).getroot()
    # SSP order: ssd:System, then ssd:Units, then ssd:DefaultExperiment
    assert [etree.QName(el).localname for el in root] == ["System", "Units", "DefaultExperiment"]
    defined = {u.get("name"): dict(u.find("ssc:BaseUnit", NS).attrib) for u in root.find("ssd:Units", NS)}
    assert set(defined) == {u for u in _connector_units(root).values() if u}
    assert defined["N"] == {"kg": "1", "m": "1", "s": "-2"}
    assert defined["1"] == {}
    md = read_model_description(str(structure.component("dynamics").fmu))
    rad_s = next(u.baseUnit for u in md.unitDefinitions if u.name == "rad/s")
    assert defined["rad/s"] == {"s": str(rad_s.s), "rad": str(rad_s.rad)} == {"s": "-1", "rad": "1"}
    # reading ignores what it does not need
    assert read_system(path).connections == structure.connections


def test_integer_and_string_connectors_have_no_unit():
    root = etree.parse(str(SYSTEMS / "proximity.ssd")).getroot()
    for con in root.iterfind(".//ssd:Connector", NS):
        if con[0].tag != q("ssc:Real"):
            assert con[0].get("unit") is None, con.get("name")


@pytest.mark.fmu
def test_libcosim_runs_a_system_with_units(shipped, tmp_path):
    pytest.importorskip("libcosimpy")
    from rpo.systems.libcosim_run import run_libcosim

    structure = shipped("truth_loop")
    write_ssd(structure, tmp_path / "SystemStructure.ssd")
    assert b'unit="N"' in (tmp_path / "SystemStructure.ssd").read_bytes()
    out = run_libcosim(tmp_path, 2.0, structure.base_step, ["dynamics.r_TC_H[2]"])
    assert len(out) == 20
    assert out["dynamics.r_TC_H[2]"][-1] == pytest.approx(18.0, abs=0.01)  # station keeping at 18 m
