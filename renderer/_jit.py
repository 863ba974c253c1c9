"""Load the numba kernels with a persistent on-disk cache.

numba's trap (measured in docs/renderer.md, "Renderer choice"): the first
stereo pair costs 6-12 s of JIT compilation with a cold cache on an idle
machine, 0.3-0.6 s with a warm one. numba keys its cache on
the source file's path and time stamp, and an FMU's sources live in a fresh
temporary folder on every run, so a plain ``cache=True`` is always cold there.
Hence: :mod:`rpo.renderer.kernels` (and :mod:`rpo.renderer.raster_kernels`) is copied (once per content hash) to
``$RPO_CACHE_DIR`` (default ``~/.cache/rpo-cosim``) ``/kernels/`` and imported
from that stable path, with ``NUMBA_CACHE_DIR`` pointing at
``$RPO_CACHE_DIR/numba`` unless the user set it. ``OMP_WAIT_POLICY=PASSIVE``
stops idle OpenMP workers from spinning against the rest of the simulation.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

_KERNELS_SRC = Path(__file__).with_name("kernels.py")
_RASTER_SRC = Path(__file__).with_name("raster_kernels.py")
_loaded: dict[Path, ModuleType] = {}


def cache_dir() -> Path:
    """The per-user cache root of rpo-cosim: ``$RPO_CACHE_DIR``, else ``~/.cache/rpo-cosim``.

    The one definition: the numba kernels here and the built FMUs
    (:mod:`rpo.fmus.locations`) share it.
    """
    if os.environ.get("RPO_CACHE_DIR"):
        return Path(os.environ["RPO_CACHE_DIR"]).expanduser()
    return Path.home() / ".cache" / "rpo-cosim"


def _configure_numba() -> None:
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir() / "numba"))
    if "numba" in sys.modules:  # imported earlier by someone else: make it re-read the cache dir
        from numba.core import config
        config.reload_config()


def kernels() -> ModuleType:
    """The compiled shading kernel module (imported once per process)."""
    return _load(_KERNELS_SRC, "rpo_renderer_kernels")


def raster_kernels() -> ModuleType:
    """The compiled rasteriser module (imported once per process)."""
    return _load(_RASTER_SRC, "rpo_renderer_raster_kernels")


def _load(source: Path, prefix: str) -> ModuleType:
    """Import ``source`` from its copy in the user cache (named by content hash)."""
    if source in _loaded:
        return _loaded[source]
    _configure_numba()
    src = source.read_bytes()
    digest = hashlib.sha256(src).hexdigest()[:16]
    name = f"{prefix}_{digest}"
    if name in sys.modules:  # another FMU in this interpreter loaded the same kernels
        _loaded[source] = sys.modules[name]
        return _loaded[source]
    folder = cache_dir() / "kernels"
    target = folder / f"{name}.py"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not target.is_file() or target.read_bytes() != src:
            # write atomically: two FMUs may start at once
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
            with os.fdopen(fd, "wb") as fh:
                fh.write(src)
            os.replace(tmp, target)
    except OSError:
        target = source  # read-only home: fall back (cache may then be cold)
    spec = importlib.util.spec_from_file_location(name, target)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _loaded[source] = module
    return module
