"""Orbital and attitude dynamics of target and chaser (paper §3, Fig. 9)."""

from rpo.blocks.dynamics.block import DynamicsBlock
from rpo.blocks.dynamics.spec import SPEC

__all__ = ["DynamicsBlock", "SPEC"]
