"""Orbital and attitude dynamics of target and chaser (paper §3, Fig. 9)."""

from blocks.dynamics.block import DynamicsBlock
from blocks.dynamics.spec import SPEC

__all__ = ["DynamicsBlock", "SPEC"]
