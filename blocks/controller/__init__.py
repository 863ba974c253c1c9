"""Sliding-mode guidance and control of the chaser (Terui §3.1-3.2, eqs. 6-16)."""

from rpo.blocks.controller.allocation import ThrusterAllocator
from rpo.blocks.controller.block import ControllerBlock
from rpo.blocks.controller.guidance import WaypointTable, smoothstep5
from rpo.blocks.controller.spec import SPEC

__all__ = ["ControllerBlock", "SPEC", "ThrusterAllocator", "WaypointTable", "smoothstep5"]
