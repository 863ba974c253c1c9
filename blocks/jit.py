"""Numba kernels of the blocks, loaded from a stable path with a disk cache.

numba keys its cache on the source file's path and time stamp, and an FMU's
sources live in a fresh temporary folder on every run, so a plain
``cache=True`` would compile again at every start (seconds). As the
renderer does (``rpo.renderer._jit``), a kernel module is copied once per
content hash to ``$RPO_CACHE_DIR`` (default ``~/.cache/rpo-cosim``)
``/kernels/`` and imported from there, with ``NUMBA_CACHE_DIR`` at
``$RPO_CACHE_DIR/numba`` unless the user set it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType


def cache_dir() -> Path:
    """``$RPO_CACHE_DIR``, else ``~/.cache/rpo-cosim`` (the renderer's and the FMUs' root too)."""
    if os.environ.get("RPO_CACHE_DIR"):
        return Path(os.environ["RPO_CACHE_DIR"]).expanduser()
    return Path.home() / ".cache" / "rpo-cosim"


def _configure_numba() -> None:
    os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir() / "numba"))
    if "numba" in sys.modules:  # imported earlier: make it re-read the cache dir
        from numba.core import config  # noqa: PLC0415

        config.reload_config()


def load_kernels(source: Path, prefix: str) -> ModuleType:
    """Import the kernel module ``source`` from its copy in the kernel cache.

    Parameters
    ----------
    source : Path
        The module's file inside the package.
    prefix : str
        Module name prefix; the name is ``<prefix>_<hash of the source>``.

    Returns
    -------
    ModuleType
        The module, imported once per process (FMUs in one interpreter share it).
    """
    src = source.read_bytes()
    name = f"{prefix}_{hashlib.sha256(src).hexdigest()[:16]}"
    if name in sys.modules:
        return sys.modules[name]
    _configure_numba()
    folder = cache_dir() / "kernels"
    target = folder / f"{name}.py"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not target.is_file() or target.read_bytes() != src:
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")  # atomic: two FMUs may start at once
            with os.fdopen(fd, "wb") as fh:
                fh.write(src)
            os.replace(tmp, target)
    except OSError:
        target = source  # read-only home: import in place (the cache may then be cold)
    spec = importlib.util.spec_from_file_location(name, target)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
