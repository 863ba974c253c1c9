"""Fault injection on what crosses the connections (libcosim's manipulators).

Each fault drops what a component publishes after some of its steps; the
components downstream keep the previous values (for the camera: they see no
new ``frame_count`` and coast). Nothing in the master loop knows about them.
"""

from __future__ import annotations

import numpy as np

from rpo.systems.master.run import Manipulator


class RandomDrops(Manipulator):
    """Drop each output of ``component`` with probability ``fraction`` (seeded)."""

    def __init__(self, component: str, fraction: float, seed: int = 0) -> None:
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"drop fraction must be in [0, 1], got {fraction}")
        self.component, self.fraction = component, fraction
        self._rng = np.random.default_rng(seed)
        self.dropped: list[float] = []

    def keep_publish(self, component: str, t_start: float, t_end: float) -> bool:
        if component != self.component:
            return True
        if self._rng.random() < self.fraction:
            self.dropped.append(t_start)
            return False
        return True


class Blackout(Manipulator):
    """Drop every output of ``component`` from steps that start in ``[start, stop)``."""

    def __init__(self, component: str, start: float, stop: float) -> None:
        if stop <= start:
            raise ValueError(f"blackout must end after it starts, got [{start}, {stop})")
        self.component, self.start, self.stop = component, start, stop
        self.dropped: list[float] = []

    def keep_publish(self, component: str, t_start: float, t_end: float) -> bool:
        if component == self.component and self.start <= t_start + 1e-9 < self.stop:
            self.dropped.append(t_start)
            return False
        return True
