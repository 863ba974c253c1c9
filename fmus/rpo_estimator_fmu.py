"""FMU of the vision estimator (blocks.estimator, Terui Fig. 4, eqs. 4-5)."""

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.fmus._expose import BlockFmu


class RpoEstimator(BlockFmu):
    """Co-simulation slave around :class:`~blocks.estimator.block.VisionEstimatorBlock`."""

    block_class = VisionEstimatorBlock
