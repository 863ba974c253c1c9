"""FMU of the example coarse sun sensor (docs/new-block.md)."""

from rpo.fmus._expose import BlockFmu
from rpo_example_sunsensor import SunSensorBlock


class RpoSunSensor(BlockFmu):
    """Co-simulation slave around :class:`rpo_example_sunsensor.SunSensorBlock`."""

    block_class = SunSensorBlock
