"""Fault injection on what crosses the connections (libcosim's manipulators).

A manipulator only edits values; here: it may drop what a component
publishes after one of its steps. The components downstream keep the
previous values (for the camera: they see no new ``frame_count`` and coast).
Nothing in the stepping algorithm knows about any particular fault.
"""

from __future__ import annotations

import numpy as np

from rpo.systems.errors import SystemStructureError


class Manipulator:
    """Edits what crosses the connections (fault injection); the base keeps everything."""

    def keep_publish(self, component: str, t_start: float, t_end: float) -> bool:
        """False drops the outputs ``component`` produced by its step ``[t_start, t_end]``."""
        return True


class RandomDrops(Manipulator):
    """Drop each output of ``component`` with probability ``fraction`` (seeded).

    Parameters
    ----------
    component : str
        Instance whose publications are dropped.
    fraction : float
        Probability of a drop per step, in [0, 1].
    seed : int
        Seed of the drop sequence.
    """

    def __init__(self, component: str, fraction: float, seed: int = 0) -> None:
        if not 0.0 <= fraction <= 1.0:
            raise SystemStructureError(f"drop fraction must be in [0, 1], got {fraction}", component)
        self.component, self.fraction, self.seed = component, fraction, seed  # seed kept for run.json
        self._rng = np.random.default_rng(seed)
        self.dropped: list[float] = []  # start times of the dropped steps [s]

    def keep_publish(self, component: str, t_start: float, t_end: float) -> bool:
        """Draw a drop for ``component``'s step; keep every other component."""
        if component != self.component:
            return True
        if self._rng.random() < self.fraction:
            self.dropped.append(t_start)
            return False
        return True


class Blackout(Manipulator):
    """Drop every output of ``component`` from steps that start in ``[start, stop)``.

    Parameters
    ----------
    component : str
        Instance that goes dark.
    start, stop : float
        The window [s]; ``stop > start``.
    """

    def __init__(self, component: str, start: float, stop: float) -> None:
        if stop <= start:
            raise SystemStructureError(f"blackout must end after it starts, got [{start}, {stop})", component)
        self.component, self.start, self.stop = component, start, stop
        self.dropped: list[float] = []  # start times of the dropped steps [s]

    def keep_publish(self, component: str, t_start: float, t_end: float) -> bool:
        """Drop ``component``'s steps that start in the window."""
        if component == self.component and self.start <= t_start + 1e-9 < self.stop:
            self.dropped.append(t_start)
            return False
        return True
