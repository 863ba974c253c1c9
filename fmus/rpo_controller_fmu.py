"""FMU of the sliding-mode controller (blocks.controller, Terui eqs. 6-16)."""

from typing import Any

from blocks.controller import ControllerBlock
from fmus._expose import BlockFmu


class RpoController(BlockFmu):
    """Co-simulation slave around :class:`~blocks.controller.ControllerBlock`."""

    block_class = ControllerBlock

    def _checked_inputs(self) -> dict[str, Any]:
        # NaN estimates are a documented input of this block (it coasts, see
        # blocks/controller/block.py), not a step error: let them through.
        return ControllerBlock.accept_inputs(self._gather(ControllerBlock.spec.inputs))
