"""Replay camera FMU: recorded stereo pairs from a folder, rectified, as lossless image text."""

from pythonfmu.default_experiment import DefaultExperiment

from rpo.blocks.replay.block import ReplayBlock
from rpo.fmus._expose import BlockFmu


class RpoImageReplay(BlockFmu):
    # the CG camera's 5 s step; any step works (the pair latest at or before each step's start)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=5.0)
    block_class = ReplayBlock
