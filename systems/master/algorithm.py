"""The stepping algorithm of the master: which component steps when, and when its outputs count.

A pure object (no FMI, no I/O) in libcosim's sense of an *algorithm*: it only
steps slaves and transfers values, against two small protocols,
:class:`StepSlave` (``do_step``) and :class:`Exchange` (the transfer of inputs
and outputs, :class:`~rpo.systems.master.connections.Transfers` for FMUs).
The execution (:mod:`rpo.systems.master.run`) owns the slaves, the observers
and the manipulators; it hands the last two in as :class:`StepHooks`.

Rules (see :mod:`rpo.systems.master.scheduler` for the order):

* time is integer ticks, ``t_n = t0 + n*h0``; a component with decimation
  ``k`` steps at the ticks with ``n % k == 0``, by ``k*h0``, its last step
  clipped to the stop time;
* before its step a component is fed the latest published outputs of its
  sources (zero-order hold: inputs are sampled only at its own ticks, a slow
  source's outputs are held until it publishes again);
* ``gauss-seidel``: outputs are published right after the step, so components
  later in the order see them in the same tick;
* ``jacobi``: outputs are published at the end of the tick, after every due
  component has stepped (one step of delay on every edge);
* ``end-of-step``: outputs of the step ``[t, t + k*h0]`` are published at the
  tick ``t + k*h0`` where that step ends (a slow component's result is not
  seen before its step is over; one step of delay on every edge too).
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Protocol, Sequence

from rpo.systems.errors import SystemStructureError

ALGORITHMS = ("gauss-seidel", "jacobi", "end-of-step")


class StepSlave(Protocol):
    """What the algorithm needs of a slave: one co-simulation step."""

    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` [s] with the inputs held."""


class Exchange(Protocol):
    """The transfer of values along the connections."""

    def feed(self, name: str) -> None:
        """Set the inputs of ``name`` from the latest published outputs."""

    def read_outputs(self, name: str) -> Any:
        """Read the connected outputs of ``name`` (after its step)."""

    def publish(self, name: str, values: Any) -> None:
        """Make ``values`` the latest outputs of ``name``."""


class StepHooks(Protocol):
    """Observers and manipulators, as the algorithm sees them."""

    def observe(self, name: str, t_end: float) -> None:
        """``name`` has finished its step ending at ``t_end`` [s]."""

    def keep(self, name: str, t_start: float, t_end: float) -> bool:
        """False drops what ``name`` produced by its step ``[t_start, t_end]``."""


class FixedStepAlgorithm:
    """Fixed-step multi-rate stepping on integer ticks.

    Parameters
    ----------
    order : sequence of str
        Component names in stepping order (the Gauss-Seidel order).
    decimation : mapping of str to int
        ``k`` per component: its step is ``k * h0``.
    t0, h0 : float
        Start time and base step [s].
    n_ticks : int
        Ticks in the run; the stop time is ``t0 + n_ticks * h0``.
    algorithm : {"gauss-seidel", "jacobi", "end-of-step"}
        When a step's outputs are published (module docstring).

    Raises
    ------
    SystemStructureError
        Unknown algorithm, or a decimation that is not a positive integer.
    """

    def __init__(self, order: Sequence[str], decimation: Mapping[str, int], t0: float, h0: float,
                 n_ticks: int, algorithm: str = "gauss-seidel") -> None:
        if algorithm not in ALGORITHMS:
            raise SystemStructureError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}", "algorithm")
        bad = [f"{n}: decimation {decimation[n]!r}" for n in order if not (isinstance(decimation[n], int)
                                                                           and decimation[n] >= 1)]
        if bad:
            raise SystemStructureError(bad, "algorithm")
        self.schedule = tuple((name, decimation[name]) for name in order)
        self.t0, self.h0, self.n_ticks, self.algorithm = t0, h0, n_ticks, algorithm
        self._held: dict[int, list[tuple[str, Any]]] = {}  # tick -> outputs published at its end - 1

    def time(self, n: int) -> float:
        """Time of tick ``n`` [s], computed, never accumulated."""
        return self.t0 + n * self.h0

    def due(self, n: int) -> list[tuple[str, float]]:
        """``(name, h)`` of the components stepping at tick ``n``, in order (``h`` clipped)."""
        return [(name, min(k, self.n_ticks - n) * self.h0) for name, k in self.schedule if n % k == 0]

    def tick(self, n: int, slaves: Mapping[str, StepSlave], exchange: Exchange,
             hooks: StepHooks | None = None, cpu: dict[str, float] | None = None) -> None:
        """Step every component due at tick ``n`` and publish per the algorithm.

        ``cpu`` (optional) accumulates the wall time of each component's
        hand-over, step, observers and publication [s].
        """
        t = self.t0 + n * self.h0
        for name, k in self.schedule:
            if n % k:
                continue
            c0 = time.perf_counter()
            ticks = min(k, self.n_ticks - n)
            h = ticks * self.h0
            exchange.feed(name)
            slaves[name].do_step(t, h)
            values = exchange.read_outputs(name)
            if hooks is not None:
                hooks.observe(name, t + h)
            if hooks is None or hooks.keep(name, t, t + h):
                if self.algorithm == "gauss-seidel":
                    exchange.publish(name, values)
                else:
                    # published at the end of tick n (jacobi) or of the step's last tick
                    release = n if self.algorithm == "jacobi" else n + ticks - 1
                    self._held.setdefault(release, []).append((name, values))
            if cpu is not None:
                cpu[name] += time.perf_counter() - c0
        for name, values in self._held.pop(n, ()):
            exchange.publish(name, values)
