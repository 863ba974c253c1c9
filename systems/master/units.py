"""``results.units.json``: the unit of every column of ``results.csv``.

A CSV header has room for names only, and FMPy's ``read_csv`` reads exactly
one header row, so the units go beside it: ``{"time": "s", "dynamics.r_TC_H[1]":
"m", ..., "estimator.est_valid": null}``, in column order, the unit as the
FMU's model description states it (``null`` where it states none: Integers,
Booleans, and Reals without a unit).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

from rpo.systems.master.observers import Observer
from rpo.systems.outputs import write_atomic


def column_units(slaves: Mapping[str, Any], columns: list[str]) -> dict[str, str | None]:
    """``{column: unit}`` for ``"component.variable"`` columns, ``time`` first.

    Parameters
    ----------
    slaves : mapping of str to slave
        By component name; each has ``variables`` (FMPy's, by name).
    columns : list of str
        The recorded columns, as in ``results.csv`` (without ``time``).
    """
    out: dict[str, str | None] = {"time": "s"}
    for column in columns:
        comp, _, var = column.partition(".")
        out[column] = getattr(slaves[comp].variables.get(var), "unit", None)  # in-process blocks: none
    return out


class UnitsSidecar(Observer):
    """Write ``results.units.json`` when the run starts (a failed run keeps it too).

    Parameters
    ----------
    path : str or Path
        Where to write, normally beside ``results.csv``.
    slaves : mapping of str to slave
        The run's slaves, by component name (read once, at the start).

    Raises
    ------
    OutputError
        From ``on_start``: the folder is not writable or the disk is full.
    """

    def __init__(self, path: str | Path, slaves: Mapping[str, Any]) -> None:
        self.path, self._slaves = Path(path), slaves

    def on_start(self, columns, t0, t_stop):
        # atomic: a reader never sees half a file; a failed write is an OutputError
        write_atomic(self.path, json.dumps(column_units(self._slaves, list(columns)), indent=1) + "\n")
