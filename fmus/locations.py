"""Where built FMUs and caches live: a checkout's ``build/`` or a per-user cache.

In a checkout (an editable install, ``pyproject.toml`` beside ``fmus/``) the
FMUs go to ``build/fmus/``, which the shipped ``.ssd`` files name as
``../build/fmus/X.fmu``. Installed into site-packages nothing may be written
next to the code: FMUs go to the per-user cache, one folder per version
(sources of another version never mix), unless the user names a folder.

Precedence of the FMU folder: the ``folder`` argument, then ``$RPO_FMU_DIR``,
then ``build/fmus/`` in a checkout, then ``<cache>/fmus/<version>``, where
``<cache>`` is ``$RPO_CACHE_DIR``, else ``~/.cache/rpo-cosim``.
"""

from __future__ import annotations

import os
from pathlib import Path

import rpo
from rpo.renderer._jit import cache_dir  # the one cache root, shared with the numba kernels

# the package root: the repository in a checkout, site-packages/rpo when installed
REPO = Path(__file__).resolve().parent.parent
# where the shipped .ssd files point (``systems/../build/fmus``), installed or not
SHIPPED_FMU_DIR = REPO / "build" / "fmus"


def in_checkout() -> bool:
    """True when the code runs from a source checkout (not from site-packages)."""
    # site-packages/rpo has the same folders but never the project file
    return (REPO / "pyproject.toml").is_file()


def fmu_dir(folder: str | Path | None = None) -> Path:
    """The folder the project's FMUs are built into and loaded from.

    Parameters
    ----------
    folder : str or Path, optional
        A folder the user names; wins over everything else.

    Returns
    -------
    Path
        ``folder``, ``$RPO_FMU_DIR``, ``build/fmus`` of a checkout, or the
        per-user cache ``<cache>/fmus/<version>`` (in that order).
    """
    if folder is not None:
        return Path(folder).expanduser()
    if os.environ.get("RPO_FMU_DIR"):
        return Path(os.environ["RPO_FMU_DIR"]).expanduser()
    if in_checkout():
        return SHIPPED_FMU_DIR
    return cache_dir() / "fmus" / rpo.__version__

