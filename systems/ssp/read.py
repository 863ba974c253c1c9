"""Read an ``.ssd`` (or zipped ``.ssp``) into a :class:`SystemStructure`."""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path
from typing import Any

from lxml import etree

from rpo.systems import values
from rpo.systems.archives import check_archive
from rpo.systems.errors import SystemStructureError
from rpo.systems.ssp.xml import NS, OSP_ANNOTATION, RPO_ANNOTATION, SSV_TYPES, parse, q
from rpo.systems.structure import Component, Connection, SystemStructure

# extracted .ssp archives live as long as the process (FMUs are loaded from them)
_EXTRACTED: list[tempfile.TemporaryDirectory] = []


def read_system(path: str | Path) -> SystemStructure:
    """Load a system file.

    Parameters
    ----------
    path : str or Path
        An ``.ssd`` file, or an ``.ssp`` zip holding ``SystemStructure.ssd``
        and the FMUs it names.

    Raises
    ------
    SystemStructureError
        The file is missing, not XML, or not a valid SSD (message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise SystemStructureError(f"system file not found: {path}", path.name)
    if path.suffix.lower() == ".ssp":
        path = _extract_ssp(path)
    root = parse(path)
    return _structure(root, path)


def _extract_ssp(path: Path) -> Path:
    # the folder is removed at interpreter exit (SIGTERM included: the master turns it into an
    # orderly stop) and at once when the archive is refused, so a failed load leaves nothing
    tmp = tempfile.TemporaryDirectory(prefix="rpo-ssp-")
    try:
        try:
            with zipfile.ZipFile(path) as archive:
                check_archive(archive, path.name)  # before one byte is written: zip bombs
                archive.extractall(tmp.name)
        except zipfile.BadZipFile:
            raise SystemStructureError("not a zip archive", path.name) from None
        except OSError as exc:  # a full disk, a file-size limit
            raise SystemStructureError(f"cannot extract into {tmp.name}: {exc.strerror}", path.name) from None
        ssd = Path(tmp.name) / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SystemStructureError("archive has no SystemStructure.ssd", path.name)
    except BaseException:
        tmp.cleanup()
        raise
    _EXTRACTED.append(tmp)
    return ssd


def _structure(root: etree._Element, path: Path) -> SystemStructure:
    src = path.name
    if root.tag != q("ssd:SystemStructureDescription"):
        raise SystemStructureError(f"root element is {etree.QName(root).localname}, not ssd:SystemStructureDescription", src)
    system = root.find("ssd:System", NS)
    if system is None:
        raise SystemStructureError("no ssd:System element", src)
    start, stop, base = _default_experiment(root, src)
    structure = SystemStructure(name=system.get("name") or root.get("name") or path.stem,
                                base_step=base, start_time=start, stop_time=stop)
    elements = system.find("ssd:Elements", NS)
    problems: list[str] = []  # bad parameter values, all of them listed in one error
    for el in ([] if elements is None else elements.findall("ssd:Component", NS)):
        structure.components.append(_component(el, path.parent, src, problems))
    if problems:
        raise SystemStructureError(problems, src)
    order = system.find(f"ssd:Annotations/ssc:Annotation[@type='{RPO_ANNOTATION}']/rpo:InitializationOrder", NS)
    if order is not None:
        structure.initialization_order = (order.get("components") or "").split()
    stepping = system.find(f"ssd:Annotations/ssc:Annotation[@type='{RPO_ANNOTATION}']/rpo:SteppingOrder", NS)
    if stepping is not None:
        structure.stepping_order = (stepping.get("components") or "").split()
    for con in system.findall("ssd:Connections/ssd:Connection", NS):
        attrs = [con.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector")]
        if not all(attrs):
            raise SystemStructureError(f"line {con.sourceline}: ssd:Connection lacks start/end element or connector", src)
        structure.connections.append(Connection(*attrs))
    return structure


def _default_experiment(root: etree._Element, src: str) -> tuple[float, float | None, float]:
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is None:
        raise SystemStructureError("no ssd:DefaultExperiment (the base step is read from it)", src)
    start = _float(exp.get("startTime", "0"), "startTime", src)
    stop = _float(exp.get("stopTime"), "stopTime", src) if exp.get("stopTime") else None
    algo = exp.find(f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    if algo is None or algo.get("baseStepSize") is None:
        raise SystemStructureError("no osp:FixedStepAlgorithm baseStepSize in ssd:DefaultExperiment", src)
    return start, stop, _float(algo.get("baseStepSize"), "baseStepSize", src)


def _component(el: etree._Element, folder: Path, src: str, problems: list[str]) -> Component:
    name, source = el.get("name"), el.get("source")
    if not name or not source:
        raise SystemStructureError(f"line {el.sourceline}: ssd:Component needs name and source", src)
    hint = el.find(f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/osp:StepSizeHint", NS)
    step = _float(hint.get("value"), f"{name} StepSizeHint", src) if hint is not None else None
    params: dict[str, Any] = {}
    for binding in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if binding.get("source"):
            ssv = folder / binding.get("source")
            pset = parse(ssv)
            if pset.tag != q("ssv:ParameterSet"):
                raise SystemStructureError("root element is not ssv:ParameterSet", ssv.name)
            params.update(_parameters(pset, ssv.name, problems))
        else:
            for pset in binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
                params.update(_parameters(pset, src, problems))
    return Component(name, (folder / source).resolve(), step, params)


def _parameters(pset: etree._Element, src: str, problems: list[str]) -> dict[str, Any]:
    """The typed values of an ``ssv:ParameterSet``; bad values go to ``problems``."""
    out: dict[str, Any] = {}
    for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        typed = next((c for c in p if isinstance(c.tag, str)), None)
        if not name or typed is None or typed.get("value") is None:
            raise SystemStructureError(f"line {p.sourceline}: ssv:Parameter needs a name and a typed value", src)
        kind, raw = etree.QName(typed).localname, typed.get("value")
        if kind not in SSV_TYPES:
            raise SystemStructureError(f"parameter {name}: unsupported type ssv:{kind}", src)
        try:
            out[name] = values.parse(kind, raw)
        except ValueError as exc:
            where = f" in {src}" if src.endswith(".ssv") else ""
            problems.append(f"line {p.sourceline}{where}: parameter {name} (ssv:{kind}): {exc}")
    return out


def _float(raw: str | None, what: str, src: str) -> float:
    try:
        return float(raw)
    except (TypeError, ValueError):
        raise SystemStructureError(f"{what}: not a number: {raw!r}", src) from None
