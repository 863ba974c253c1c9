"""FMU of the sliding-mode controller (blocks.controller, Terui eqs. 6-16)."""

from rpo.blocks.controller import ControllerBlock
from rpo.fmus._expose import BlockFmu


class RpoController(BlockFmu):
    """Co-simulation slave around :class:`~blocks.controller.ControllerBlock`."""

    block_class = ControllerBlock
