"""rpo-cosim: co-simulation of vision-based proximity operations (Terui, JAXA).

This file is the ``rpo`` package itself. The repository keeps its fixed
top-level folders (``blocks/``, ``renderer/``, ``fmus/``, ``systems/``) and
``pyproject.toml`` maps them into this one namespace: ``rpo.blocks``,
``rpo.renderer``, ``rpo.fmus``, ``rpo.systems``. It lives in
``systems/_root/`` only because the repository's top level is fixed.

Importing ``rpo`` stays cheap: every FMU's interpreter imports it before
``rpo.blocks``, so the Python API below is loaded on first use only.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.2.0"

# public name -> module that defines it (loaded on first attribute access)
_API = {
    "run": "rpo.systems.api",
    "Result": "rpo.systems.api",
    "load_system": "rpo.systems.api",
    "build_fmus": "rpo.systems.api",
    "export": "rpo.systems.api",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(import_module(_API[name]), name)
    raise AttributeError(f"module 'rpo' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
