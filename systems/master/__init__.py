"""The fixed-step multi-rate co-simulation master on FMPy's ``FMU2Slave``."""
