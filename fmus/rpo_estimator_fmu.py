"""FMU of the vision estimator (blocks.estimator, Terui Fig. 4, eqs. 4-5)."""

from pythonfmu.default_experiment import DefaultExperiment

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.fmus._expose import BlockFmu


class RpoEstimator(BlockFmu):
    """Co-simulation slave around :class:`~rpo.blocks.estimator.block.VisionEstimatorBlock`."""

    # the filters' 0.2 s prediction step of the proximity system; stop: one camera period
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=0.2)
    block_class = VisionEstimatorBlock
