"""``results.csv`` rows formatted and written by a helper process, on the other core.

Turning floats into their shortest round-trip text (``repr``) is most of what
recording costs: ~0.5 µs a value, 60 µs a row of the main job's 117 columns,
more than a dynamics step. :class:`CsvWriter
<rpo.systems.master.observers.CsvWriter>` therefore hands each row to a helper
process as raw doubles (bit for bit, a few µs) and the helper formats and
writes it, while the master goes on stepping.

What stays as before:

* the master creates the file fresh and writes the header itself (a bad
  folder or a planted link is refused at the start, in the master);
* the helper writes the rows of each batch in one ``write`` of whole lines
  (:class:`~rpo.systems.outputs.LineWriter`); a failed write (full disk,
  file-size limit) cuts the file back to its whole lines and ends the helper,
  and the master raises the helper's one-line :class:`OutputError` at its
  next row or at the end of the run;
* the helper ignores SIGINT and SIGTERM and ends only when its pipe closes:
  a master stopped by a signal, or killed outright, still leaves every row it
  handed over on disk as whole lines. The master hands rows over in batches
  (:data:`BATCH_BYTES`, or at once after :data:`BATCH_SECONDS` without one) and
  the rest at the end of the run, also a failed or stopped one: only a master
  killed outright (SIGKILL) loses the rows of its last batch.

The text is the same as the in-process writer's (:class:`RowText`).
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from array import array
from pathlib import Path
from typing import Any

from rpo.systems.errors import OutputError
from rpo.systems.outputs import LineWriter

_FLOATS, _TEXT = b"F", b"T"
#: a batch of rows handed to the helper at once [bytes] (a pipe holds 64 KiB)
BATCH_BYTES = 8192
#: a row coming this long after the last hand-over is handed over at once [s]
BATCH_SECONDS = 0.2
_CHILD = "from rpo.systems.master.csv_helper import helper_main; helper_main()"


class RowText:
    """The text of successive rows, reusing a value's text when it equals the one above.

    repr is most of the cost; equal nonzero floats have the same bits, so the
    same repr; 0.0 and -0.0 compare equal but print apart, so a zero is
    reused only when it is the very same object.
    """

    def __init__(self, n: int) -> None:
        self._prev: list[Any] = [None] * n
        self._texts: list[str] = [""] * n

    def line(self, values: list[Any]) -> str:
        """One CSV line (newline included) of ``values``, floats as ``repr``."""
        if len(values) == len(self._texts) and set(map(type, values)) == {float}:
            texts = [text if (v is p or (v == p and v != 0.0)) else repr(v)
                     for v, p, text in zip(values, self._prev, self._texts)]
        else:
            texts = [literal(v) for v in values]
        self._prev, self._texts = values, texts
        return ",".join(texts) + "\n"


def literal(v: Any) -> str:
    """A value as CSV text: booleans ``1``/``0``, numbers as the repr of a float."""
    if isinstance(v, bool):
        return "1" if v else "0"
    return repr(float(v))


class HelperWriter:
    """The master's end: rows to the helper process through a pipe.

    Parameters
    ----------
    lines : LineWriter
        The fresh file with its header written; handed over to the helper
        (the master closes its own descriptor).
    n : int
        Values per row (``time`` included).

    Raises
    ------
    OSError
        The helper process could not be started (the caller writes in-process).
    """

    def __init__(self, lines: LineWriter, n: int) -> None:
        self.path, self.n = lines.path, n
        fd = lines._fd
        self._proc = subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(lines.path), str(fd), str(lines._size), str(lines.lines), str(n)],
            stdin=subprocess.PIPE, stderr=subprocess.PIPE, pass_fds=(fd,), bufsize=0)
        lines.close()  # the helper holds the file now
        self._pipe = self._proc.stdin.fileno()
        self._error: str | None = None
        self._pending = bytearray()  # rows not handed over yet (at most a batch)
        self._handed = 0.0  # when rows were last handed over (perf_counter)

    def write(self, values: list[Any], floats: bool = False, packed: bytes | None = None) -> None:
        """Hand one row over (raises the helper's OutputError if it has stopped).

        ``floats``: the caller knows every value is a Python float (no check).
        ``packed``: ``array("d", values).tobytes()`` if the caller has it already.

        Rows come in batches of up to :data:`BATCH_BYTES`: one ``os.write``
        and one wake-up of the helper per batch instead of per row (each cost
        the master ~10 us a row at every base step). A row that comes
        :data:`BATCH_SECONDS` or more after the last hand-over goes at once,
        so sparse rows are never held back.
        """
        pending = self._pending
        if len(values) == self.n and (floats or set(map(type, values)) == {float}):
            pending += _FLOATS
            pending += packed if packed is not None else array("d", values).tobytes()
        else:
            text = ",".join(literal(v) for v in values).encode()
            pending += _TEXT + struct.pack("<I", len(text)) + text
        if len(pending) >= BATCH_BYTES or time.perf_counter() - self._handed >= BATCH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Hand the rows still held over now."""
        view, done = memoryview(bytes(self._pending)), 0
        self._pending.clear()
        self._handed = time.perf_counter()
        try:
            while done < len(view):
                done += os.write(self._pipe, view[done:])
        except OSError:  # the helper is gone: its message says why
            raise OutputError(self._stopped()) from None

    def close(self, ok: bool) -> None:
        """Hand the last rows over, close the pipe and wait for the helper to write them.

        Raises
        ------
        OutputError
            The helper failed (only when ``ok``: a run that failed already keeps its own error).
        """
        try:
            self.flush()
        except OutputError:
            if ok:
                self._proc.stdin.close()
                self._proc.wait()
                raise
        self._proc.stdin.close()
        self._proc.wait()
        if self._proc.returncode != 0 and ok:
            raise OutputError(self._stopped())
        self._proc.stderr.close()

    def _stopped(self) -> str:
        if self._error is None:
            self._proc.wait()
            text = self._proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
            code = self._proc.returncode
            self._error = text[-1] if text else f"{self.path}: the CSV writer process stopped (exit {code})"
        return self._error


class _Adopted(LineWriter):
    """A :class:`LineWriter` on a file the master created and opened (its header written)."""

    def __init__(self, path: str, fd: int, size: int, lines: int) -> None:  # noqa: D107 - no super(): no new file
        self.path, self._fd, self._size, self.lines = Path(path), fd, size, lines

    def write_lines(self, lines: list[str], what: str) -> None:
        """Append whole ``lines`` in one write, or none of them (as :meth:`write` does one)."""
        self.write("".join(lines), what)
        self.lines += len(lines) - 1  # write() counted the batch as one line


def _records(buf: bytearray, row_bytes: int) -> tuple[list[Any], int]:
    """The whole records at the head of ``buf``: values (a row's doubles) or text, and their length."""
    out, pos, end_of_data = [], 0, len(buf)
    while pos < end_of_data:
        if buf[pos] == _FLOATS[0]:
            end = pos + 1 + row_bytes
            if end > end_of_data:
                break
            values = array("d")
            values.frombytes(buf[pos + 1:end])
            out.append(values.tolist())
        else:
            if pos + 5 > end_of_data:
                break
            (length,) = struct.unpack_from("<I", buf, pos + 1)
            end = pos + 5 + length
            if end > end_of_data:
                break
            out.append(bytes(buf[pos + 5:end]).decode())
        pos = end
    return out, pos


def helper_main() -> None:
    """The helper process: read rows from stdin until it closes, write them as lines.

    Whatever arrived at once (a batch from the master) is formatted and written
    in one ``write`` of whole lines; a record cut short by the pipe's end (the
    master died halfway through it) is not a row.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # only the pipe's end stops it (module docstring)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    path, fd, size, count, n = sys.argv[1], *map(int, sys.argv[2:6])
    lines, text, source = _Adopted(path, fd, size, count), RowText(n), sys.stdin.buffer
    buf = bytearray()
    try:
        while chunk := source.read1(1 << 16):
            buf += chunk
            records, used = _records(buf, 8 * n)
            del buf[:used]
            if not records:
                continue
            batch = [text.line(r) if isinstance(r, list) else r + "\n" for r in records]
            lines.write_lines(batch, f"the row at t={float(batch[0].split(',', 1)[0]):g} s")
    except OutputError as exc:
        print(exc, file=sys.stderr)
        sys.exit(3)
    finally:
        lines.close()
