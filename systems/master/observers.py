"""Observers watch a run; they never change it (libcosim's observer concept).

The master calls ``on_start(columns, t0, t_stop)`` once, ``on_sample(t, row)``
at every output interval, ``on_step(component, t_end, view)`` after each
component step (to read values that are not recorded, e.g. image strings,
through a read-only :class:`SlaveView`),
``on_progress(t)`` now and then, and ``on_finish(ok, message)`` exactly once,
also when the run fails, so what was recorded before a failure is on disk.
"""

from __future__ import annotations

import csv
import os
import warnings
from array import array
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rpo.systems.errors import OutputError
from rpo.systems.master.csv_helper import HelperWriter, RowText
from rpo.systems.outputs import LineWriter


class _Readable(Protocol):
    name: str
    variables: dict

    def vr(self, name: str) -> int: ...

    def type_of(self, name: str) -> str: ...

    def get_typed(self, kind: str, vrs: list[int]) -> list[Any]: ...


class SlaveView:
    """Read-only access to one component's variables, by FMI variable name.

    Observers get this instead of the live slave: they can look, not step,
    set or terminate. Strings come back as ``str``.
    """

    __slots__ = ("_slave",)

    def __init__(self, slave: _Readable) -> None:
        self._slave = slave

    @property
    def name(self) -> str:
        """Instance name of the component."""
        return self._slave.name

    def get(self, *names: str) -> list[Any]:
        """Current values of ``names``, in that order (one read per FMI type).

        Raises
        ------
        KeyError
            A name that is not a variable of this component.
        """
        slave, out = self._slave, [None] * len(names)
        unknown = [n for n in names if n not in slave.variables]
        if unknown:
            raise KeyError(f"{slave.name}: no variable {unknown[0]!r}")
        by_type: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            by_type.setdefault(slave.type_of(n), []).append(i)
        for kind, idx in by_type.items():
            for i, v in zip(idx, slave.get_typed(kind, [slave.vr(names[i]) for i in idx])):
                out[i] = v.decode() if isinstance(v, bytes) else v
        return out

    def __getitem__(self, name: str) -> Any:
        return self.get(name)[0]


class FloatRow(list):
    """A recorded row whose values are all Python floats, as the master records them.

    Writers take it as it is, without checking each value's type (~2.5 us a
    row of 53 values); a plain list is checked.
    """

    __slots__ = ()


class Observer:
    """Base class with no-op hooks."""

    def on_start(self, columns: list[str], t0: float, t_stop: float) -> None: ...

    def on_sample(self, t: float, row: list[Any]) -> None: ...

    def on_step(self, component: str, t_end: float, view: SlaveView) -> None: ...

    def on_progress(self, t: float) -> None: ...

    def on_finish(self, ok: bool, message: str = "") -> None: ...


#: rows of doubles a :class:`CsvWriter` keeps in memory beside its file [bytes]: the main job's
#: 10 001 rows of 123 columns are 9.8 MB, and parsing them back costs ~0.6 s
MIRROR_BYTES = 16 * 2**20


class CsvWriter(Observer):
    """Stream samples to a CSV file that ``fmpy.util.read_csv`` reads.

    The file is created fresh (a link at its path is removed, never
    followed) and each row goes to disk in one write as it is recorded: a
    run that ends at ``t``, however it ends, keeps every sample before ``t``
    as whole lines. A write that fails (full disk, file-size limit) cuts the
    file back to its whole lines and raises
    :class:`~rpo.systems.errors.OutputError`.

    Rows are formatted and written by a helper process
    (:mod:`~rpo.systems.master.csv_helper`) so that the master's core only
    hands raw values over; ``helper=False``, or a helper that cannot start,
    writes in this process instead (the same text).

    Beside the file it keeps the rows' doubles in memory up to
    :data:`MIRROR_BYTES` (:meth:`mirrored`), so that the report of a run
    reads its samples without parsing the file again. A longer run drops
    them at that size: memory stays bounded however long the run.
    """

    def __init__(self, path: str | Path, helper: bool = True) -> None:
        self.path = Path(path)
        self.stamp: tuple | None = None  # (device, inode, size, mtime) of the finished file
        self._helper_wanted = helper
        self._lines: LineWriter | None = None
        self._helper: HelperWriter | None = None
        self._text = RowText(0)
        self._names: list[str] = []
        self._mirror: bytearray | None = None  # every row's doubles so far; None once dropped
        self._finished_ok = False

    def on_start(self, columns, t0, t_stop):
        self._names = ["time", *columns]
        self._mirror, self._finished_ok = bytearray(), False
        self._lines = LineWriter(self.path)
        self._lines.write(",".join(f'"{c}"' for c in self._names) + "\n", "the header")
        self._text = RowText(len(columns) + 1)
        if self._helper_wanted:
            try:
                self._helper = HelperWriter(self._lines, len(columns) + 1)
                self._lines = None
            except OSError:  # no helper process here (a restricted host): write in-process
                self._helper = None

    def on_sample(self, t, row):
        values = [float(t), *row]
        floats = type(row) is FloatRow
        packed = array("d", values).tobytes() if floats else None  # once, for the helper and the copy
        if self._helper is not None:
            self._helper.write(values, floats=floats, packed=packed)
        else:
            self._lines.write(self._text.line(values), f"the row at t={t:g} s")
        if self._mirror is not None:
            # float(v) of each value, as the file's repr
            self._mirror += packed if packed is not None else array("d", values).tobytes()
            if len(self._mirror) > MIRROR_BYTES:
                self._mirror = None

    def mirrored(self) -> np.ndarray | None:
        """The samples written, from memory: what :func:`read_results` reads back from the file.

        Returns
        -------
        ndarray or None
            Structured, ``time`` and one float64 field per column, the same
            doubles as the file's (values are written with ``repr``); None if
            the run did not finish cleanly or wrote more than :data:`MIRROR_BYTES`.
        """
        if self._mirror is None or not self._finished_ok:
            return None
        dtype = np.dtype([(n, np.float64) for n in self._names])
        values = np.frombuffer(self._mirror, dtype=np.float64).reshape(-1, len(self._names))
        self._mirror = None  # handed over once: the array now owns the only reference
        return values.view(dtype).ravel()

    def on_finish(self, ok, message=""):
        helper, self._helper = self._helper, None
        if self._lines is not None:
            self._lines.close()
            self._lines = None
        try:
            if helper is not None:
                helper.close(ok)
        finally:
            self.stamp = file_stamp(self.path)
        self._finished_ok = ok  # only once every row is on disk: the copy is then what the file holds


def file_stamp(path: Path) -> tuple | None:
    """What identifies one version of a file: device, inode, size, mtime (None if gone)."""
    try:
        st = os.stat(path, follow_symlinks=False)
    except OSError:
        return None
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def read_results(path: str | Path, stamp: tuple | None = None) -> np.ndarray:
    """Read a ``results.csv`` back as the structured array a run records.

    Values are written with ``repr``, so they read back bit for bit.

    Parameters
    ----------
    path : str or Path
        The file :class:`CsvWriter` wrote.
    stamp : tuple, optional
        :func:`file_stamp` of the file when the run finished; a file that has
        changed since (another run into the folder) is refused.

    Returns
    -------
    ndarray
        Structured: ``time`` and one float64 field per column.

    Raises
    ------
    OutputError
        The file is gone, changed since the run, or not a results file.
    """
    path = Path(path)
    if stamp is not None and file_stamp(path) != stamp:
        raise OutputError(f"{path}: changed or removed since the run wrote it; run again to read its samples")
    try:
        with open(path, newline="") as f:
            names = next(csv.reader([f.readline()]), [])
            if not names or names[0] != "time":
                raise ValueError("no header line starting with time")
            dtype = np.dtype([(n, np.float64) for n in names])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # a run stopped before its first row: empty
                values = np.loadtxt(f, delimiter=",", dtype=np.float64, ndmin=2)
    except (OSError, ValueError, StopIteration) as exc:
        raise OutputError(f"{path}: not a readable results file: {exc}") from None
    if values.size == 0:
        return np.empty(0, dtype=dtype)
    if values.shape[1] != len(names):
        raise OutputError(f"{path}: {values.shape[1]} values per row for {len(names)} columns")
    # all fields float64: a row of the 2-D array has the layout of one record
    return np.ascontiguousarray(values).view(dtype).ravel()


class MemoryRecorder(Observer):
    """Keep samples in memory; :meth:`result` gives a structured array."""

    def __init__(self) -> None:
        self.columns: list[str] = []
        self.rows: list[tuple] = []

    def on_start(self, columns, t0, t_stop):
        self.columns = list(columns)

    def on_sample(self, t, row):
        self.rows.append((float(t), *row) if type(row) is FloatRow else (float(t), *(float(v) for v in row)))

    def result(self) -> np.ndarray:
        dtype = [("time", np.float64)] + [(c, np.float64) for c in self.columns]
        return np.array(self.rows, dtype=dtype)


class ProgressBar(Observer):
    """A tqdm bar in simulated seconds."""

    def __init__(self, label: str = "rpo") -> None:
        self.label, self._bar, self._last = label, None, 0.0

    def on_start(self, columns, t0, t_stop):
        from tqdm import tqdm

        self._bar = tqdm(total=round(t_stop - t0, 6), desc=self.label, unit="s sim", leave=True, mininterval=0.5,
                         bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]")
        self._t0 = self._last = t0

    def on_progress(self, t):
        self._bar.update(t - self._last)
        self._last = t

    def on_finish(self, ok, message=""):
        if self._bar is not None:
            self._bar.close()
