"""Exception classes of the block layer (ports and parameters).

They subclass the built-ins (python-control's habit) so callers may catch
``ValueError`` without knowing about rpo-cosim. The base ``RpoError`` lives
in :mod:`rpo.errors`, below every layer; it is re-exported here for the
blocks, the renderer and the FMU wrappers.
"""

from __future__ import annotations

from rpo.errors import RpoError

__all__ = ["RpoError", "PortError", "ParameterError", "StateError"]


class PortError(RpoError, ValueError):
    """An input or output value has the wrong size, type or is not finite."""


class ParameterError(RpoError, ValueError):
    """A block parameter is unknown, of the wrong size or out of bounds."""


class StateError(RpoError, ArithmeticError):
    """A block's outputs (its state, seen from outside) are not finite: NaN or inf."""
