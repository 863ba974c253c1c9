"""FMU of the orbital and attitude dynamics (blocks.dynamics, paper section 3, Fig. 9)."""

from rpo.blocks.dynamics import DynamicsBlock
from rpo.fmus._expose import BlockFmu


class RpoDynamics(BlockFmu):
    """Co-simulation slave around :class:`~blocks.dynamics.DynamicsBlock`."""

    block_class = DynamicsBlock
