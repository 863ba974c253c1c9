"""The output folder of a run: exclusive, fresh files, whole lines, atomic writes.

- :func:`claim` holds an ``fcntl.flock`` on ``<folder>/.rpo.lock`` for as long
  as a run (and its report) writes there: a second run into the same folder,
  from another process or thread, is refused with one line. The kernel drops
  the lock when the process ends however it ends, so a killed run leaves no
  stale lock (the empty file stays; it blocks nothing).
- :func:`create_fresh` removes whatever is at a path (a file, a symbolic link
  planted there) and creates a new file with ``O_EXCL | O_NOFOLLOW``: nothing
  is ever written through a link found in the folder.
- :class:`LineWriter` writes one whole line per ``write`` call and, when the
  disk is full or a file-size limit is hit, cuts the file back to the last
  whole line before raising :class:`~rpo.systems.errors.OutputError`.
- :func:`write_atomic` writes a temporary file beside the target and renames
  it over the target (``os.replace``), for files whose partial form misleads
  (``summary.json``).
"""

from __future__ import annotations

import errno
import fcntl
import os
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from rpo.systems.errors import OutputError

__all__ = ["LOCK_NAME", "claim", "create_fresh", "LineWriter", "write_atomic"]

LOCK_NAME = ".rpo.lock"

# folders this process holds: resolved path -> [fd, owning thread, depth]; a run nested in
# another of the same thread (rpo.run -> simulate_system) re-enters, anyone else is refused
_HELD: dict[Path, list] = {}
_HELD_GUARD = threading.Lock()


def unusable_folder(folder: Path) -> str | None:
    """Create ``folder`` if missing; why it cannot hold results, or ``None``.

    The one check of an output folder: :func:`claim` and the master's
    up-front :func:`rpo.systems.master.checks.check_out_dir` both use it.
    """
    if folder.exists() and not folder.is_dir():
        return f"output folder {folder} is an existing file, not a folder"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create output folder {folder}: {exc.strerror or exc}"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"output folder {folder} is not writable"
    return None


@contextmanager
def claim(folder: str | Path) -> Iterator[Path]:
    """Hold ``folder`` for one run; created if missing.

    Parameters
    ----------
    folder : str or Path
        The output folder.

    Yields
    ------
    Path
        ``folder``.

    Raises
    ------
    OutputError
        Another run writes there, the folder cannot be created, or its lock
        file is a link.
    """
    folder = Path(folder)
    problem = unusable_folder(folder)
    if problem:
        raise OutputError(f"out: {problem}")
    key, me = folder.resolve(), threading.get_ident()
    with _HELD_GUARD:
        held = _HELD.get(key)
        if held is not None and held[1] != me:
            raise OutputError(f"{folder}: in use by another run in this process; choose another output folder")
        if held is None:
            held = _HELD[key] = [_lock(key, folder), me, 0]
        held[2] += 1
    try:
        yield folder
    finally:
        with _HELD_GUARD:
            held[2] -= 1
            if held[2] == 0:
                del _HELD[key]
                os.close(held[0])  # closing the descriptor releases the flock


def _lock(key: Path, folder: Path) -> int:
    try:
        fd = os.open(key / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        why = "is a symbolic link" if exc.errno == errno.ELOOP else f"cannot be opened: {exc.strerror}"
        raise OutputError(f"{folder / LOCK_NAME}: {why}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        other = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
        os.close(fd)
        raise OutputError(f"{folder}: in use by another run (pid {other}); wait for it or choose "
                          "another output folder") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)  # for the message of the run that is refused
    return fd


def create_fresh(path: str | Path) -> int:
    """Create ``path`` as a new, empty file and open it for writing.

    Whatever was there is removed first: a link is removed, never followed.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    int
        A raw file descriptor (the caller closes it).

    Raises
    ------
    OutputError
        ``path`` is a folder, or cannot be removed or created.
    """
    path = Path(path)
    try:
        path.unlink(missing_ok=True)
        # O_EXCL: if anyone planted a link since the unlink, this fails instead of following it
        return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        what = "is a folder" if exc.errno in (errno.EISDIR, errno.EPERM) and path.is_dir() else exc.strerror
        raise OutputError(f"{path}: cannot create: {what}") from None


class LineWriter:
    """A fresh file written one whole line at a time.

    Parameters
    ----------
    path : str or Path
        Created fresh (:func:`create_fresh`).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.lines = 0
        self._size = 0  # bytes of whole lines on disk
        self._fd: int | None = create_fresh(self.path)

    def write(self, line: str, what: str = "a line") -> None:
        """Append ``line`` (ending in a newline) whole, or not at all.

        Parameters
        ----------
        line : str
            One line, newline included.
        what : str
            What the line is, for the message (``"the row at t=5 s"``).

        Raises
        ------
        OutputError
            The write failed (full disk, file-size limit); the file is cut
            back to the whole lines before this one.
        """
        data = memoryview(line.encode())
        done = 0
        try:
            while done < len(data):  # a short write (the limit reached) is completed or fails next
                done += os.write(self._fd, data[done:])
        except OSError as exc:
            try:
                os.ftruncate(self._fd, self._size)
            except OSError:
                pass
            code = errno.errorcode.get(exc.errno, str(exc.errno))
            raise OutputError(f"{self.path}: writing {what} failed: {exc.strerror} ({code}); the file keeps "
                              f"its {self.lines} whole lines before it") from None
        self._size += len(data)
        self.lines += 1

    def close(self) -> None:
        """Close the file (again: nothing)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one.

    A temporary file beside ``path`` is written, synced and renamed over it;
    the rename replaces a link at ``path`` itself, never its target.

    Parameters
    ----------
    path : str or Path
        The file; its folder must exist.
    data : str or bytes
        Text is written as UTF-8.

    Raises
    ------
    OutputError
        The folder is not writable or the disk is full (nothing replaced).
    """
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else bytes(data)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o644)  # mkstemp's 0600 would hide a summary from the group
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: cannot write: {exc.strerror}") from None
        raise
