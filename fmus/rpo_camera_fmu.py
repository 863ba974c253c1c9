"""Stereo camera FMU (5 s step): pose and sun in, base64 PNG images out."""

from fmus._expose import BlockFmu
from renderer.block import CameraBlock


class RpoCamera(BlockFmu):
    block_class = CameraBlock
