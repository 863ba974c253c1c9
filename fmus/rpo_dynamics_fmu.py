"""FMU of the orbital and attitude dynamics (blocks.dynamics, paper section 3, Fig. 9)."""

from pythonfmu.default_experiment import DefaultExperiment

from rpo.blocks.dynamics import DynamicsBlock
from rpo.fmus._expose import BlockFmu


class RpoDynamics(BlockFmu):
    """Co-simulation slave around :class:`~rpo.blocks.dynamics.DynamicsBlock`."""

    # the systems' 0.1 s step; stop: 1000 steps (fmpy simulate coarsens its step beyond 1000)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=100.0, step_size=0.1)
    block_class = DynamicsBlock
