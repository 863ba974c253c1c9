"""Limits on what an archive (``.ssp``, ``.fmu``) may expand to before it is extracted.

A zip names the size of every member in its central directory, and
:mod:`zipfile` never inflates a member past that size, so checking the
declared sizes before extracting bounds what reaches the disk. The limits are
generous for real systems (the project's FMUs expand to about 1.2 MB each)
and refuse a zip bomb (4.4 MB expanding to 4 GiB) before one byte is written.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass

from rpo.systems.errors import SystemStructureError

__all__ = ["ArchiveLimits", "LIMITS", "check_archive"]


@dataclass(frozen=True)
class ArchiveLimits:
    """What one archive may hold.

    Attributes
    ----------
    max_total_bytes : int
        Sum of the members' uncompressed sizes [bytes].
    max_members : int
        Number of members (files and folders).
    max_ratio : float
        Uncompressed / compressed size of one member; only checked for
        members larger than ``ratio_floor_bytes`` (small text files
        legitimately compress far better than binaries).
    ratio_floor_bytes : int
        Members up to this uncompressed size are exempt from the ratio [bytes].
    """

    max_total_bytes: int = 1 << 30  # 1 GiB
    max_members: int = 10_000
    max_ratio: float = 100.0
    ratio_floor_bytes: int = 1 << 20  # 1 MiB


LIMITS = ArchiveLimits()


def check_archive(archive: zipfile.ZipFile, source: str, limits: ArchiveLimits = LIMITS) -> None:
    """Refuse an archive that would expand past ``limits``.

    Parameters
    ----------
    archive : zipfile.ZipFile
        The open archive (only its central directory is read).
    source : str
        The file's name, for the message.
    limits : ArchiveLimits
        Default :data:`LIMITS`.

    Raises
    ------
    SystemStructureError
        One line naming the archive, the limit and the value that broke it.
    """
    members = archive.infolist()
    if len(members) > limits.max_members:
        raise SystemStructureError(f"archive has {len(members)} members, more than the limit of "
                                   f"{limits.max_members}", source)
    total = sum(m.file_size for m in members)
    if total > limits.max_total_bytes:
        raise SystemStructureError(f"archive expands to {total} bytes, more than the limit of "
                                   f"{limits.max_total_bytes} bytes", source)
    for m in members:
        if m.file_size > limits.ratio_floor_bytes and m.file_size > limits.max_ratio * max(m.compress_size, 1):
            ratio = m.file_size / max(m.compress_size, 1)
            raise SystemStructureError(f"member {m.filename!r} expands {ratio:.0f}-fold ({m.compress_size} -> "
                                       f"{m.file_size} bytes), more than the limit of {limits.max_ratio:g}", source)
