"""SSP XML namespaces and the one safe parser.

libcosim reads the literal prefixes ``ssd:``, ``ssc:``, ``ssv:`` and ``osp:``
(boost property_tree, no namespace resolution), so the writer must use exactly
these prefixes. Parsing never resolves entities nor touches the network.
"""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from rpo.systems.errors import SystemStructureError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "rpo": "https://rpo-cosim.org/SSP/Annotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
RPO_ANNOTATION = "org.rpo-cosim"
SSV_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}


def q(prefixed: str) -> str:
    """Clark name ``{uri}local`` of ``prefix:local``."""
    prefix, local = prefixed.split(":")
    return f"{{{NS[prefix]}}}{local}"


def parse(path: Path) -> etree._Element:
    """Parse an SSP XML file safely; malformed XML becomes a one-line error."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        return etree.parse(str(path), parser).getroot()
    except OSError as exc:
        raise SystemStructureError(f"cannot read {path}: {exc}", Path(path).name) from None
    except etree.XMLSyntaxError as exc:
        # libxml2 may put a line break inside its message; the error stays one line
        reason = " ".join(str(exc).split())
        raise SystemStructureError(f"malformed XML: {reason}", Path(path).name) from None
