"""What pythonfmu leaves out of a ``modelDescription.xml``, added at build time.

:meth:`rpo.fmus._expose.BlockFmu.to_xml` (called once, by the FMU build)
hands pythonfmu's tree to :func:`complete`, which adds from the block's
:class:`~rpo.blocks.ports.BlockSpec`:

* ``UnitDefinitions`` (SI base-unit exponents, :mod:`rpo.fmus.units`) and a
  ``unit`` attribute on every ``Real`` whose port has one;
* ``ModelStructure/InitialUnknowns``: the outputs are computed during
  initialisation (``initial="approx"`` or ``"calculated"``), and FMI asks for
  them there.

The outputs' start values are :func:`initial_outputs`: what the block
returns from ``initialize`` with default parameters and inputs, so a tool
that shows start values shows the values the FMU really starts from.
"""

from __future__ import annotations

from typing import Any
from xml.etree.ElementTree import Element, SubElement

from rpo.blocks.ports import Block, BlockSpec
from rpo.fmus.units import si_unit, unit_definitions


def initial_outputs(block_class: type[Block], t0: float = 0.0) -> dict[str, Any]:
    """The block's outputs after initialising with default parameters and inputs.

    Parameters
    ----------
    block_class : type of Block
        The FMU's block.
    t0 : float
        Start time [s] (the FMU's ``DefaultExperiment`` starts at 0).

    Returns
    -------
    dict
        Output values by port name, in the block's own form.
    """
    block = block_class(None)
    return block.initialize(t0, {p.name: p.default_value() for p in block_class.spec.inputs})


def complete(root: Element, spec: BlockSpec) -> Element:
    """Add units and ``InitialUnknowns`` to pythonfmu's model description ``root``.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        ``fmiModelDescription`` as pythonfmu builds it.
    spec : BlockSpec
        The block's declaration: the unit of every variable.

    Raises
    ------
    UnitError
        A port or parameter declares a unit string that is not known.
    """
    units = _units_by_variable(spec)
    used = set()
    variables = root.find("ModelVariables")
    for var in variables:
        real, unit = var.find("Real"), units.get(var.get("name"))
        if real is not None and unit is not None:
            real.set("unit", unit)
            used.add(unit)
    if used:
        # FMI 2.0 order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
        cosim = list(root).index(root.find("CoSimulation"))
        root.insert(cosim + 1, unit_definitions(used))
    _initial_unknowns(root.find("ModelStructure"), list(variables))
    return root


def _units_by_variable(spec: BlockSpec) -> dict[str, str]:
    """FMI scalar name -> unit, checking every declared unit (integers' too)."""
    out = {}
    for port in (*spec.params, *spec.inputs, *spec.outputs):
        if si_unit(port.unit, f"{spec.name}.{port.name}") is not None and port.kind == "real":
            out.update(dict.fromkeys(port.fmi_names, port.unit))  # FMI 2.0: only Reals carry a unit
    return out


def _initial_unknowns(structure: Element, variables: list[Element]) -> None:
    indices = [i + 1 for i, v in enumerate(variables)
               if v.get("causality") == "output" and v.get("initial") in ("approx", "calculated")]
    if not indices:
        return
    # no dependencies attribute: depends on every parameter and input (FMI 2.0, 2.2.8)
    unknowns = Element("InitialUnknowns")
    for index in indices:
        SubElement(unknowns, "Unknown", index=str(index))
    outputs = structure.find("Outputs")
    structure.insert(0 if outputs is None else list(structure).index(outputs) + 1, unknowns)
