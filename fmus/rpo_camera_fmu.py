"""Stereo camera FMU (5 s step): pose and sun in, base64 PNG images out."""

from rpo.fmus._expose import BlockFmu
from rpo.renderer.block import CameraBlock


class RpoCamera(BlockFmu):
    block_class = CameraBlock
