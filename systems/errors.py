"""Errors raised by the system layer (structure, SSP files, the master)."""

from __future__ import annotations

from rpo.errors import RpoError


class SystemStructureError(RpoError, ValueError):
    """A system description is malformed or inconsistent (all problems listed)."""

    def __init__(self, problems: list[str] | str, source: str = "system"):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__(f"{source}: " + "; ".join(self.problems))


class FmuStepError(RpoError, RuntimeError):
    """An FMU call failed during a run.

    Attributes
    ----------
    component : str
        Instance name in the system.
    t : float
        Simulation time at which the call was made [s].
    status : str
        FMI status label (``discard``, ``error``, ``fatal``).
    log : list of str
        The FMU's own log messages for this instance.
    """

    def __init__(self, component: str, t: float, function: str, status: str, log: list[str]):
        self.component, self.t, self.status, self.log = component, t, status, list(log)
        reason = log[-1] if log else "no message from the FMU"
        super().__init__(f"{component} at t={t:.6g} s: {function} returned {status}: {reason}")


class FmuFileError(SystemStructureError):
    """An ``.fmu`` file cannot be loaded: not an FMU, corrupt or incomplete (all problems listed)."""


class OutputError(RpoError, RuntimeError):
    """An output folder or file cannot be used: in use by another run, a link, a full disk."""


class OperatingPointError(SystemStructureError):
    """A linearisation lacks a parameter that fixes its operating point (all missing names listed)."""
