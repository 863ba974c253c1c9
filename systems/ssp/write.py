"""Write a :class:`SystemStructure` as an ``.ssd`` (or an ``.ssp`` with its FMUs).

The output is what libcosim's ``ssp_parser`` reads: literal ``ssd:/ssc:/ssv:/
osp:`` prefixes, an ``ssd:Connector`` (with its ``ssc:`` type) for every
connected variable, parameters inline as ``ssv:ParameterSet``, each step as an
``osp:StepSizeHint`` and the base step as ``osp:FixedStepAlgorithm``.

A ``Real`` connector carries the ``unit`` of its FMU variable, and the units
used are defined once in ``ssd:Units`` (``ssc:Unit`` with ``ssc:BaseUnit``
exponents), copied from the FMUs' ``UnitDefinitions``.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from lxml import etree

from rpo.systems.errors import SystemStructureError
from rpo.systems.ssp.xml import NS, OSP_ANNOTATION, RPO_ANNOTATION, q
from rpo.systems.structure import Component, SystemStructure, variables

_TYPES = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}
# FMI 2.0 BaseUnit attributes, which SSP 1.0's ssc:BaseUnit shares
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")


def write_ssd(structure: SystemStructure, path: str | Path, fmu_source=None) -> Path:
    """Write ``structure`` to ``path``.

    Parameters
    ----------
    fmu_source : callable, optional
        ``fmu_source(component) -> str`` gives the ``source`` attribute;
        default: the FMU path relative to the ``.ssd`` folder.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmu_source is None:
        def fmu_source(comp: Component) -> str:
            return Path(os.path.relpath(comp.fmu.resolve(), path.parent.resolve())).as_posix()
    root = _document(structure, fmu_source)
    etree.ElementTree(root).write(str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return path


def write_ssp(structure: SystemStructure, path: str | Path) -> Path:
    """Zip ``SystemStructure.ssd`` with the FMUs under ``resources/``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    root = _document(structure, lambda c: f"resources/{c.fmu.name}")
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                                              pretty_print=True))
        for fmu in sorted({c.fmu.resolve() for c in structure.components}):
            archive.write(fmu, f"resources/{fmu.name}")
    return path


def _document(structure: SystemStructure, fmu_source) -> etree._Element:
    root = etree.Element(q("ssd:SystemStructureDescription"), nsmap=NS, name=structure.name, version="1.0")
    system = etree.SubElement(root, q("ssd:System"), name=structure.name)
    elements = etree.SubElement(system, q("ssd:Elements"))
    for comp in structure.components:
        _component(elements, structure, comp, fmu_source(comp))
    cons = etree.SubElement(system, q("ssd:Connections"))
    for con in structure.connections:
        etree.SubElement(cons, q("ssd:Connection"), startElement=con.src, startConnector=con.src_var,
                         endElement=con.dst, endConnector=con.dst_var)
    stepping = getattr(structure, "stepping_order", [])
    if structure.initialization_order or stepping:
        # rpo's own annotation (other tools skip unknown annotation types)
        ann = etree.SubElement(etree.SubElement(system, q("ssd:Annotations")), q("ssc:Annotation"), type=RPO_ANNOTATION)
        if structure.initialization_order:
            etree.SubElement(ann, q("rpo:InitializationOrder"), components=" ".join(structure.initialization_order))
        if stepping:
            etree.SubElement(ann, q("rpo:SteppingOrder"), components=" ".join(stepping))
    _units(root, structure)
    exp = etree.SubElement(root, q("ssd:DefaultExperiment"), startTime=repr(float(structure.start_time)))
    if structure.stop_time is not None:
        exp.set("stopTime", repr(float(structure.stop_time)))
    algo = etree.SubElement(_osp_annotation(exp), q("osp:Algorithm"))
    etree.SubElement(algo, q("osp:FixedStepAlgorithm"), baseStepSize=repr(float(structure.base_step)))
    return root


def _component(parent, structure: SystemStructure, comp: Component, source: str) -> None:
    el = etree.SubElement(parent, q("ssd:Component"), name=comp.name, source=source,
                          type="application/x-fmu-sharedlibrary")
    fmi_vars = variables(comp.fmu) if comp.fmu.is_file() else {}
    used = [(c.src_var, "output") for c in structure.connections if c.src == comp.name]
    used += [(c.dst_var, "input") for c in structure.connections if c.dst == comp.name]
    if used:
        connectors = etree.SubElement(el, q("ssd:Connectors"))
        for var, kind in dict.fromkeys(used):
            con = etree.SubElement(connectors, q("ssd:Connector"), name=var, kind=kind)
            typed = etree.SubElement(con, q(f"ssc:{_type_of(fmi_vars, var, None)}"))
            unit = getattr(fmi_vars.get(var), "unit", None)
            if unit and typed.tag == q("ssc:Real"):
                typed.set("unit", unit)
    if comp.params:
        pvals = etree.SubElement(etree.SubElement(etree.SubElement(el, q("ssd:ParameterBindings")),
                                                  q("ssd:ParameterBinding")), q("ssd:ParameterValues"))
        pset = etree.SubElement(pvals, q("ssv:ParameterSet"), version="1.0", name=f"{comp.name}_parameters")
        params = etree.SubElement(pset, q("ssv:Parameters"))
        for name, value in comp.params.items():
            note = comp.notes.get(name) or (comp.notes.get(name[:-3]) if name.endswith("[1]") else None)
            if note:
                params.append(etree.Comment(f" {note.replace('--', '- -')} "))
            p = etree.SubElement(params, q("ssv:Parameter"), name=name)
            kind = _type_of(fmi_vars, name, value)
            etree.SubElement(p, q(f"ssv:{kind}"), value=_literal(value, kind))
    step = structure.step_of(comp)
    etree.SubElement(_osp_annotation(el), q("osp:StepSizeHint"), value=repr(float(step)))


def _units(root: etree._Element, structure: SystemStructure) -> None:
    """``ssd:Units`` (after ``ssd:System``, SSP's order) defining each connector's unit."""
    reals = [el for el in root.iter(q("ssc:Real")) if el.get("unit")]
    used = {el.get("unit") for el in reals}
    defined: dict[str, dict[str, str]] = {}
    for comp in structure.components:
        for name, base in _fmu_units(comp.fmu).items():
            if name in used and defined.setdefault(name, base) != base:
                raise SystemStructureError(f"unit {name!r}: {comp.fmu.name} defines it as {base}, "
                                           f"another FMU as {defined[name]}", structure.name)
    for el in reals:
        if el.get("unit") not in defined:  # an FMU without UnitDefinitions: nothing to copy
            del el.attrib["unit"]
    if not defined:
        return
    units = etree.Element(q("ssd:Units"))
    for name in sorted(defined):
        etree.SubElement(etree.SubElement(units, q("ssc:Unit"), name=name), q("ssc:BaseUnit"), defined[name])
    root.find(q("ssd:System")).addnext(units)


def _fmu_units(fmu: Path) -> dict[str, dict[str, str]]:
    """The FMU's UnitDefinitions: name -> BaseUnit attributes (non-default only)."""
    if not fmu.is_file():
        return {}
    out = {}
    for unit in read_model_description(str(fmu), validate=False).unitDefinitions:
        base = unit.baseUnit
        attrs = {a: repr(getattr(base, a)) if a in ("factor", "offset") else str(getattr(base, a))
                 for a in _BASE_UNITS if base is not None and getattr(base, a) != (1.0 if a == "factor" else 0)}
        out[unit.name] = attrs
    return out


def _osp_annotation(parent) -> etree._Element:
    anns = etree.SubElement(parent, q("ssd:Annotations"))
    return etree.SubElement(anns, q("ssc:Annotation"), type=OSP_ANNOTATION)


def _type_of(fmi_vars: dict, name: str, value: Any) -> str:
    # the FMU's declared type wins: a Real parameter given as 3 must stay Real
    if name in fmi_vars:
        return fmi_vars[name].type
    return _TYPES.get(type(value), "Real")


def _literal(value: Any, kind: str) -> str:
    if kind == "Boolean":
        return "true" if value and str(value).lower() not in ("false", "0") else "false"
    if kind == "Real":
        return repr(float(value))
    if kind == "Integer":
        return str(int(value))
    return str(value)
