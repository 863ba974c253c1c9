"""Physics and algorithms of rpo-cosim as plain Python (no FMI).

Every block declares its ports once (:mod:`rpo.blocks.ports`); the FMU wrappers,
the docs' variable tables and the master's connection checks derive from it.
"""

from rpo.blocks.errors import ParameterError, PortError, RpoError
from rpo.blocks.ports import Block, BlockSpec, Param, Port

__all__ = ["Block", "BlockSpec", "Param", "Port", "ParameterError", "PortError", "RpoError"]
