"""SSP (System Structure and Parameterization) files: read and write ``.ssd``/``.ssp``."""

from rpo.systems.ssp.read import read_system
from rpo.systems.ssp.write import write_ssd, write_ssp

__all__ = ["read_system", "write_ssd", "write_ssp"]
