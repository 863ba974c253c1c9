"""Pure scheduling logic of the fixed-step multi-rate master (no FMPy here).

Time is integer ticks of the base step ``h0``: tick ``n`` is ``t0 + n*h0``,
never accumulated. Component ``i`` with decimation ``k_i`` (its step is
``k_i*h0``) steps at the ticks where ``n % k_i == 0``.

Order within a tick
-------------------
*Gauss-Seidel* (default): components step one after another in
:func:`gauss_seidel_order`; a component reads the latest outputs of its
sources, so a source earlier in the order hands over the values it has just
produced in this very tick (zero added delay along the order). An edge that
goes *backwards* in the order (a feedback edge of a loop) carries the value
from the source's previous step.

*Jacobi*: every component due at tick ``n`` reads its sources' outputs as they
were at the start of the tick; new outputs are published after all of them
have stepped (every edge then carries one step of delay).

Either way inputs are sampled only at the destination's own ticks and held
over its step (zero-order hold), and a slow source's outputs are held until
it steps again.
"""

from __future__ import annotations

from typing import Iterable


def gauss_seidel_order(names: list[str], edges: Iterable[tuple[str, str]]) -> list[str]:
    """Topological order of ``names`` under ``edges`` (``src -> dst``).

    Where the graph has a cycle, the component declared first in ``names``
    among those still waiting goes next: so the declaration order in the
    system file decides where a loop is cut (its last edge into an earlier
    component is the delayed one).
    """
    preds: dict[str, set[str]] = {n: set() for n in names}
    for src, dst in edges:
        if src != dst and src in preds and dst in preds:
            preds[dst].add(src)
    order: list[str] = []
    waiting = list(names)
    while waiting:
        ready = [n for n in waiting if not (preds[n] - set(order))]
        nxt = ready[0] if ready else waiting[0]
        order.append(nxt)
        waiting.remove(nxt)
    return order


def tick_count(start: float, stop: float, base_step: float) -> int:
    """Number of base ticks from ``start`` to ``stop`` (stop rounded to a tick)."""
    n = round((stop - start) / base_step)
    if abs(start + n * base_step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise ValueError(f"stop time {stop} s is not on the base-step grid ({base_step} s from {start} s)")
    return int(n)
