"""FMU of the sliding-mode controller (blocks.controller, Terui eqs. 6-16)."""

from pythonfmu.default_experiment import DefaultExperiment

from rpo.blocks.controller import ControllerBlock
from rpo.fmus._expose import BlockFmu


class RpoController(BlockFmu):
    """Co-simulation slave around :class:`~rpo.blocks.controller.ControllerBlock`."""

    # the systems' 0.1 s step; stop: 1000 steps (fmpy simulate coarsens its step beyond 1000)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=100.0, step_size=0.1)
    block_class = ControllerBlock
