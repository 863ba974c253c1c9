"""Move connected values between slaves, resolved to value references once.

After a source steps, its connected outputs are read once (grouped by FMI
type) into :attr:`Transfers.latest`. Before a destination steps, its inputs
are set from there, again grouped by type, but only from sources that have
produced something new since the last hand-over: an FMI input keeps its value,
so a 5 s image string is copied once per image, not once per 0.1 s tick.
"""

from __future__ import annotations

import functools
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Callable

from rpo.systems.master.slaves import Slave
from rpo.systems.structure import Connection

TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass
class _Route:
    """All values one destination takes from one source, by type."""

    src: str
    # kind -> (indices into the source's output list of that kind, destination vrs)
    by_type: dict[str, tuple[list[int], list[int]]] = field(default_factory=dict)
    seen_version: int = 0  # version 0: the source has published nothing yet
    writers: list | None = None  # (kind, indices, bound setter of the destination), made at first use


class Transfers:
    """The resolved connection graph of a system."""

    def __init__(self, slaves: dict[str, Slave], connections: list[Connection]) -> None:
        self.slaves = slaves
        self.out_vrs: dict[str, dict[str, list[int]]] = {n: {k: [] for k in TYPES} for n in slaves}
        self.latest: dict[str, dict[str, list[Any]]] = {n: {k: [] for k in TYPES} for n in slaves}
        self.version: dict[str, int] = {n: 0 for n in slaves}
        self.routes: dict[str, list[_Route]] = defaultdict(list)
        self._out_kinds: dict[str, list[tuple[str, list[int]]]] = {}
        index: dict[tuple[str, str], int] = {}
        for con in connections:
            src, dst = slaves[con.src], slaves[con.dst]
            kind = src.type_of(con.src_var)
            key = (con.src, con.src_var)
            if key not in index:
                index[key] = len(self.out_vrs[con.src][kind])
                self.out_vrs[con.src][kind].append(src.vr(con.src_var))
            route = next((r for r in self.routes[con.dst] if r.src == con.src), None)
            if route is None:
                route = _Route(con.src)
                self.routes[con.dst].append(route)
            idx, vrs = route.by_type.setdefault(kind, ([], []))
            idx.append(index[key])
            vrs.append(dst.vr(con.dst_var))

    def read_outputs(self, name: str) -> dict[str, list[Any]]:
        """Read a slave's connected outputs (call after it stepped)."""
        kinds = self._out_kinds.get(name)
        if kinds is None:
            slave = self.slaves[name]
            kinds = self._out_kinds[name] = [(k, _reader(slave, k, vrs))
                                             for k, vrs in self.out_vrs[name].items() if vrs]
        return {k: read() for k, read in kinds}

    def publish(self, name: str, values: dict[str, list[Any]]) -> None:
        """Make ``values`` the latest outputs of ``name``."""
        self.latest[name].update(values)
        self.version[name] += 1

    def feed(self, name: str) -> None:
        """Set every input of ``name`` whose source has published since last time."""
        dst = self.slaves[name]
        for route in self.routes.get(name, ()):
            version = self.version[route.src]
            if version == route.seen_version:
                continue
            latest = self.latest[route.src]
            if route.writers is None:
                route.writers = [(kind, idx, _writer(dst, kind, vrs)) for kind, (idx, vrs) in route.by_type.items()]
            for kind, idx, write in route.writers:
                values = latest[kind]
                write([values[i] for i in idx])
            route.seen_version = version

    def sources_of(self) -> set[tuple[str, str]]:
        """Edges ``(src, dst)`` of the component graph."""
        return {(r.src, dst) for dst, routes in self.routes.items() for r in routes}


def _reader(slave: Any, kind: str, vrs: list[int]) -> Callable[[], list[Any]]:
    # an FMU slave binds its C call once (Slave.reader); a plain block's slave has no need
    bind = getattr(slave, "reader", None)
    return bind(kind, vrs) if bind is not None else functools.partial(slave.get_typed, kind, vrs)


def _writer(slave: Any, kind: str, vrs: list[int]) -> Callable[[list[Any]], None]:
    bind = getattr(slave, "writer", None)
    return bind(kind, vrs) if bind is not None else functools.partial(slave.set_typed, kind, vrs)
