"""SSP (System Structure and Parameterization) files: read and write ``.ssd``/``.ssp``."""

from systems.ssp.read import read_system
from systems.ssp.write import write_ssd, write_ssp

__all__ = ["read_system", "write_ssd", "write_ssp"]
