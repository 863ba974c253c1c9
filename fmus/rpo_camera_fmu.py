"""Stereo camera FMU (5 s step): pose and sun in, lossless image text out (raw or PNG)."""

from pythonfmu.default_experiment import DefaultExperiment

from rpo.fmus._expose import BlockFmu
from rpo.renderer.block import CameraBlock


class RpoCamera(BlockFmu):
    # one picture pair per 5 s step; stop: one step (a picture takes ~1 s to render)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=5.0)
    block_class = CameraBlock
