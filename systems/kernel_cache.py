"""Is the kernel cache warm for a system's FMUs? The first run's message and ``rpo build``'s warm-up (issue 13.6).

The renderer, dynamics and controller kernels are compiled by numba once and
kept in ``$NUMBA_CACHE_DIR`` (default ``$RPO_CACHE_DIR/numba``, that is
``~/.cache/rpo-cosim/numba``), shared by every checkout and install of the
same code (``docs/performance.md``). A cold cache costs the main job about
40 s more (measured 61.6 s against 18.9-20.6 s warm on the 2-core machine,
2026-12-15). numba says nothing while it compiles, so a first run would look
hung; this module tells the command line when a run is about to fill the
cache.

numba's own index is per function and signature, so "warm" is recorded here
instead: one marker file per kernel module, named by a hash of its source,
the numba and Python versions and the numba cache folder, written after a run
that used it finished. The renderer's texture bake (``$RPO_CACHE_DIR/textures``)
is keyed on the texture code the same way.
"""

from __future__ import annotations

import hashlib
import os
import sys
from importlib import metadata
from pathlib import Path
from typing import Iterable

import rpo.blocks
import rpo.renderer
from rpo.blocks.jit import cache_dir

__all__ = ["KERNELS", "cold_kernels", "mark_warm", "numba_cache_dir"]

_PKG = {"blocks": Path(rpo.blocks.__file__).parent, "renderer": Path(rpo.renderer.__file__).parent}

#: FMU file name -> the kernel modules (and the texture bake) its block compiles on first use
KERNELS: dict[str, tuple[Path, ...]] = {
    "RpoCamera.fmu": (_PKG["renderer"] / "kernels.py", _PKG["renderer"] / "raster_kernels.py",
                      _PKG["renderer"] / "texture.py"),
    "RpoDynamics.fmu": (_PKG["blocks"] / "dynamics" / "kernels.py",),
    "RpoController.fmu": (_PKG["blocks"] / "controller" / "kernels.py",),
}


def numba_cache_dir() -> Path:
    """Where numba keeps the compiled kernels: ``$NUMBA_CACHE_DIR``, else ``$RPO_CACHE_DIR/numba``."""
    return Path(os.environ.get("NUMBA_CACHE_DIR") or cache_dir() / "numba").expanduser()


def _marker(source: Path) -> Path:
    h = hashlib.sha256(source.read_bytes())
    h.update(f"{metadata.version('numba')}|{sys.version}|{numba_cache_dir().resolve()}".encode())
    return cache_dir() / "kernels" / f"warm-{source.stem}-{h.hexdigest()[:16]}"


def _sources(fmu_names: Iterable[str]) -> list[Path]:
    return sorted({s for name in fmu_names for s in KERNELS.get(Path(name).name, ())})


def cold_kernels(fmu_names: Iterable[str]) -> list[Path]:
    """The kernel modules of these FMUs that no finished run has compiled into the current cache.

    Parameters
    ----------
    fmu_names : iterable of str or Path
        The system's FMU files (only their names are read).
    """
    return [s for s in _sources(fmu_names) if not _marker(s).is_file()]


def mark_warm(fmu_names: Iterable[str]) -> None:
    """Record that a run of these FMUs finished, so their kernels are in the cache (best effort)."""
    for source in _sources(fmu_names):
        marker = _marker(source)
        try:
            marker.parent.mkdir(parents=True, exist_ok=True)
            marker.touch()
        except OSError:  # a read-only cache: the next run says "first run" again, nothing worse
            return
