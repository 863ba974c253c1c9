"""Parameter values by FMI type: parse text, check Python values.

One rule set for every way a value comes in: the ``.ssd``/``.ssv`` reader
parses ``ssv:Real/Integer/Boolean/String`` text with :func:`parse`, the
command line parses ``--set`` text by the variable's declared type, and
:meth:`~rpo.systems.structure.SystemStructure.validate` checks the Python
values an API caller set with :func:`problem`. A value that passes is safe
for FMPy's ``setReal``/``setInteger``/``setBoolean``/``setString``.
"""

from __future__ import annotations

import math
import numbers
import re
from typing import Any

__all__ = ["INT_MIN", "INT_MAX", "parse", "problem"]

# fmi2Integer is a C int (32 bits); a larger Python int would wrap in ctypes
INT_MIN, INT_MAX = -(2**31), 2**31 - 1
_INTEGER = re.compile(r"[+-]?\d+")
_TRUE, _FALSE = ("true", "1"), ("false", "0")


def parse(kind: str, raw: str) -> Any:
    """Parse the text of a value of FMI type ``kind``.

    Parameters
    ----------
    kind : {"Real", "Integer", "Boolean", "String"}
        The FMI (or SSV) type.
    raw : str
        The text, e.g. an ``ssv:Real value`` or what follows ``=`` in ``--set``.

    Returns
    -------
    float, int, bool or str

    Raises
    ------
    ValueError
        The text is not a value of that type; the message quotes it.
    """
    text = raw.strip()
    if kind == "Real":
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"expected a number, got {raw!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"expected a finite number, got {raw!r}")
        return value
    if kind == "Integer":
        if not _INTEGER.fullmatch(text):
            raise ValueError(f"expected an integer, got {raw!r}")
        value = int(text)
        if not INT_MIN <= value <= INT_MAX:
            raise ValueError(f"integer {raw!r} is out of the 32-bit range [{INT_MIN}, {INT_MAX}]")
        return value
    if kind == "Boolean":
        if text.lower() not in _TRUE + _FALSE:
            raise ValueError(f"expected true, false, 1 or 0, got {raw!r}")
        return text.lower() in _TRUE
    if kind == "String":
        return raw
    raise ValueError(f"unsupported type {kind!r}")


def problem(kind: str, value: Any) -> str | None:
    """What is wrong with a Python ``value`` for an FMI variable of type ``kind``.

    Parameters
    ----------
    kind : {"Real", "Integer", "Boolean", "String"}
        The variable's declared type.
    value : Any
        What the caller set.

    Returns
    -------
    str or None
        A short reason naming the value, or None when it is fine.
    """
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return f"expected a number, got {value!r}"
        return None if math.isfinite(value) else f"expected a finite number, got {value!r}"
    if kind == "Integer":
        if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                or not math.isfinite(value) or value != int(value):
            return f"expected an integer, got {value!r}"
        return None if INT_MIN <= int(value) <= INT_MAX else \
            f"integer {value!r} is out of the 32-bit range [{INT_MIN}, {INT_MAX}]"
    if kind == "Boolean":
        if isinstance(value, bool) or (isinstance(value, numbers.Real) and value in (0, 1)):
            return None
        return f"expected true, false, 1 or 0, got {value!r}"
    if kind == "String":
        return None if isinstance(value, (str, bytes)) else f"expected a string, got {value!r}"
    return f"unsupported type {kind!r}"
