"""Exception classes shared by every layer of rpo-cosim.

They subclass the built-ins (python-control's habit) so callers may catch
``ValueError`` or ``RuntimeError`` without knowing about rpo-cosim.
"""

from __future__ import annotations


class RpoError(Exception):
    """Base class of every error rpo-cosim raises on purpose."""


class PortError(RpoError, ValueError):
    """An input or output value has the wrong size, type or is not finite."""


class ParameterError(RpoError, ValueError):
    """A block parameter is unknown, of the wrong size or out of bounds."""
