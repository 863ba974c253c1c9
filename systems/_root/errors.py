"""The base of every error rpo-cosim raises on purpose.

It sits in the root package, below every layer (``rpo.blocks`` up to
``rpo.systems``), so the master and the SSP reader can subclass it without
importing a block; the import-linter contracts in ``pyproject.toml`` keep it
importing nothing of ``rpo``. Layers define their own subclasses next to
their code: ``rpo.blocks.errors`` (``PortError``, ``ParameterError``) and
``rpo.systems.errors`` (``SystemStructureError``, ``FmuStepError``).
"""

from __future__ import annotations

__all__ = ["RpoError"]


class RpoError(Exception):
    """Base class of every error rpo-cosim raises on purpose.

    Subclasses also derive from a built-in (``ValueError``,
    ``RuntimeError``) so that callers may catch those without knowing
    rpo-cosim; the CLI catches ``RpoError`` and prints its one line.
    """
