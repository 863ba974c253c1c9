"""The built FMUs' model descriptions: units, DefaultExperiment, initialised start values."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from rpo.fmus.units import BASE_UNITS, UNITS

pytestmark = pytest.mark.fmu

NAMES = ("RpoCamera", "RpoController", "RpoDynamics", "RpoEstimator", "RpoImageReplay")


@pytest.fixture(scope="module")
def built(fmu_dir):
    """``{name: (fmu path, FMU class)}`` for the project FMUs, built once."""
    from rpo.fmus.build import build_fmu
    from rpo.fmus.docgen import fmu_classes

    return {cls.__name__: (build_fmu(script, fmu_dir), cls) for script, cls in fmu_classes()
            if cls.__name__ in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_passes(built, name):
    assert validate_fmu(str(built[name][0])) == []


@pytest.mark.parametrize("name", NAMES)
def test_every_real_carries_its_declared_unit(built, name):
    fmu, cls = built[name]
    md = read_model_description(str(fmu))
    spec = cls.block_class.spec
    declared = {n: p.unit for p in (*spec.params, *spec.inputs, *spec.outputs) for n in p.fmi_names}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert reals
    for v in reals:
        expected = None if UNITS[declared[v.name]] is None else declared[v.name]
        assert v.unit == expected, v.name
    for v in md.modelVariables:
        if v.type != "Real":
            assert v.unit is None, v.name  # FMI 2.0: only Reals have a unit
    # each definition is the table's, with exactly the units used
    definitions = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert set(definitions) == {v.unit for v in reals if v.unit}
    for unit_name, base in definitions.items():
        si = UNITS[unit_name]
        assert {b: getattr(base, b) for b in BASE_UNITS if getattr(base, b)} == dict(si.exponents)
        assert base.factor == pytest.approx(si.factor)


def test_fmpy_info_shows_units(built):
    from fmpy.util import fmu_info

    info = fmu_info(str(built["RpoDynamics"][0]))
    line = next(ln for ln in info.splitlines() if ln.split()[:1] == ["T_C[1]"])
    assert " N m " in line


@pytest.mark.parametrize("name, step", [("RpoCamera", 5.0), ("RpoEstimator", 0.2), ("RpoController", 0.1),
                                        ("RpoDynamics", 0.1)])
def test_default_experiment_is_the_natural_step(built, name, step, project_fmus):
    from rpo.systems.library import proximity

    exp = read_model_description(str(built[name][0])).defaultExperiment
    start, stop, h = float(exp.startTime), float(exp.stopTime), float(exp.stepSize)
    assert start == 0.0 and h == step
    # a plain `fmpy simulate` takes at most 1000 steps at that step (beyond, fmpy coarsens it)
    assert 1 <= stop / h <= 1000
    # the same step as the component in the closed loop
    comp = next(c for c in proximity().components if c.fmu.stem == name)
    assert comp.step == step


def _after_initialisation(fmu, md) -> dict:
    """Every output as an FMI master reads it after initialisation with defaults."""
    slave = FMU2Slave(guid=md.guid, unzipDirectory=_unzip(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="start")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        out = {}
        for v in md.modelVariables:
            if v.causality == "output" and v.type != "String":
                get = {"Real": slave.getReal, "Integer": slave.getInteger, "Boolean": slave.getBoolean}[v.type]
                out[v.name] = get([v.valueReference])[0]
        slave.terminate()
    finally:
        slave.freeInstance()
    return out


def _unzip(fmu):
    from fmpy import extract

    return extract(str(fmu))


@pytest.mark.parametrize("name", NAMES)
def test_output_start_values_are_the_initialised_outputs(built, name):
    fmu, _ = built[name]
    md = read_model_description(str(fmu))
    actual = _after_initialisation(fmu, md)
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    for v in outputs:
        if v.type == "String":  # images: no start, computed at initialisation
            assert v.initial == "calculated" and v.start is None, v.name
            continue
        assert v.initial == "approx", v.name
        start = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true"}[v.type](v.start)
        # the XML keeps 16 significant digits
        np.testing.assert_allclose(start, actual[v.name], rtol=1e-15, atol=0, err_msg=v.name)
    # and FMI's ModelStructure lists them as initial unknowns (validate_fmu checks the set)
    assert len(md.initialUnknowns) == len(outputs)


def test_dynamics_range_start_is_the_initial_range(built):
    md = read_model_description(str(built["RpoDynamics"][0]))
    start = {v.name: float(v.start) for v in md.modelVariables if v.name.startswith("r_TC_H[")}
    assert start == {"r_TC_H[1]": 0.0, "r_TC_H[2]": 18.0, "r_TC_H[3]": 0.0}  # was start="0" before issue 16
