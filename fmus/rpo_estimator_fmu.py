"""FMU of the vision estimator (blocks.estimator, Terui Fig. 4, eqs. 4-5)."""

from typing import Any

from blocks.estimator.block import VisionEstimatorBlock
from fmus._expose import BlockFmu


class RpoEstimator(BlockFmu):
    """Co-simulation slave around :class:`~blocks.estimator.block.VisionEstimatorBlock`."""

    block_class = VisionEstimatorBlock

    def _checked_inputs(self) -> dict[str, Any]:
        # NaN inputs and unreadable images are flagged by the block
        # (meas_reliable False, the filters coast), not step errors.
        return VisionEstimatorBlock.coerce_inputs(self._gather(VisionEstimatorBlock.spec.inputs))
