"""The unit strings blocks declare, as FMI 2.0 ``UnitDefinitions``.

Every ``Port``/``Param`` unit string in the project is a key of
:data:`UNITS`, mapped to its exponents over FMI's base units (``kg``, ``m``,
``s``, ``A``, ``K``, ``mol``, ``cd``, ``rad``) and a factor to them
(``deg``: ``rad`` times pi/180). The FMU build writes them into each
``modelDescription.xml``; a unit string not in the table fails the build
with a one-line :class:`UnitError`, so a typo (``"ms"``) never reaches a
model description.

A few strings name no single unit: ``"mixed"`` (a covariance diagonal over
m², (m/s)², rad²...) maps to ``None`` and the variable gets no ``unit``
attribute. ``DN`` (grey levels) and ``px`` (pixels) are counts:
dimensionless, with their own names so tools show them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Iterable, Mapping
from xml.etree.ElementTree import Element, SubElement

from rpo.errors import RpoError

__all__ = ["SiUnit", "UNITS", "UnitError", "si_unit", "unit_definitions"]

# FMI 2.0 BaseUnit attributes, in the standard's order
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitError(RpoError, ValueError):
    """A declared unit string that is not in :data:`UNITS`."""


@dataclass(frozen=True)
class SiUnit:
    """A unit as ``factor * prod(base ** exponent)`` (FMI's ``BaseUnit``).

    Parameters
    ----------
    exponents : mapping of str to int
        Non-zero exponents by base unit name (one of :data:`BASE_UNITS`).
    factor : float
        Value of one of this unit in the base units (``deg``: pi/180).
    """

    exponents: Mapping[str, int] = field(default_factory=dict)
    factor: float = 1.0

    def __post_init__(self) -> None:
        unknown = set(self.exponents) - set(BASE_UNITS)
        if unknown:
            raise ValueError(f"not FMI base units: {sorted(unknown)}")


def _u(factor: float = 1.0, **exponents: int) -> SiUnit:
    return SiUnit(MappingProxyType(exponents), factor)


UNITS: Mapping[str, SiUnit | None] = MappingProxyType({
    "1": _u(),
    "DN": _u(),      # digital number: one grey level of the 8-bit image
    "px": _u(),      # pixel count (image sizes, windows)
    "mixed": None,   # no single unit: no unit attribute
    "m": _u(m=1),
    "s": _u(s=1),
    "kg": _u(kg=1),
    "rad": _u(rad=1),
    "deg": _u(math.pi / 180.0, rad=1),
    "1/s": _u(s=-1),
    "m/s": _u(m=1, s=-1),
    "m/s2": _u(m=1, s=-2),
    "m2/s3": _u(m=2, s=-3),  # acceleration noise PSD
    "rad/s": _u(rad=1, s=-1),
    "rad/s2": _u(rad=1, s=-2),
    "rad2/s3": _u(rad=2, s=-3),  # angular acceleration noise PSD
    "kg m2": _u(kg=1, m=2),
    "N": _u(kg=1, m=1, s=-2),
    "N s": _u(kg=1, m=1, s=-1),
    "N m": _u(kg=1, m=2, s=-2),
    "N m s": _u(kg=1, m=2, s=-1),
})


def si_unit(unit: str, where: str = "") -> SiUnit | None:
    """The :class:`SiUnit` of a declared unit string (``None``: no unit).

    Parameters
    ----------
    unit : str
        As a ``Port``/``Param`` declares it, e.g. ``"N m"``.
    where : str
        What declares it (``"dynamics.T_C"``), for the error message.

    Raises
    ------
    UnitError
        ``unit`` is not in :data:`UNITS`.
    """
    try:
        return UNITS[unit]
    except KeyError:
        raise UnitError(f"{where or 'unit'}: unknown unit {unit!r} (add it to rpo.fmus.units.UNITS; "
                        f"known: {', '.join(UNITS)})") from None


def unit_definitions(units: Iterable[str]) -> Element:
    """A ``UnitDefinitions`` element holding ``units`` (sorted, no duplicates).

    Parameters
    ----------
    units : iterable of str
        Keys of :data:`UNITS` that map to a unit (not ``None``).
    """
    root = Element("UnitDefinitions")
    for name in sorted(set(units)):
        unit = si_unit(name)
        attrib = {b: str(unit.exponents[b]) for b in BASE_UNITS if unit.exponents.get(b)}
        if unit.factor != 1.0:
            attrib["factor"] = repr(unit.factor)
        # an empty BaseUnit says "dimensionless" explicitly (no BaseUnit says "not stated")
        SubElement(SubElement(root, "Unit", name=name), "BaseUnit", attrib)
    return root
