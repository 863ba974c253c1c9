"""filterpy's ``KalmanFilter``, imported without ``scipy.stats`` and ``scipy.ndimage``.

``import filterpy.kalman`` first runs filterpy's package ``__init__``, which
imports every subpackage. ``filterpy.stats`` imports ``scipy.stats`` at its
top (about 0.4 s of the estimator FMU's start-up) and
``filterpy.discrete_bayes`` imports ``scipy.ndimage`` (about 0.06 s).
The estimator needs neither: ``KalmanFilter`` calls ``filterpy.stats.logpdf``
only when its ``log_likelihood`` is read, which the estimator never does.

So, while ``filterpy.kalman`` is imported, those two subpackages are
placeholders in ``sys.modules``. The ``logpdf`` of the ``filterpy.stats``
placeholder loads the real module on its first call. Right after the import
the placeholders are replaced by the real modules under
:class:`importlib.util.LazyLoader`: ``filterpy.stats`` and
``filterpy.discrete_bayes`` (as attributes, or imported again) are filterpy's
own modules, executed on their first attribute access. When any of these
modules is already loaded, this is a plain import.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from typing import Any

_DEFERRED = ("filterpy.stats", "filterpy.discrete_bayes")


def _logpdf(*args: Any, **kwargs: Any) -> Any:
    """filterpy.stats.logpdf, loaded on the first call."""
    import filterpy.stats

    return filterpy.stats.logpdf(*args, **kwargs)


def _lazy(name: str) -> types.ModuleType:
    """The module ``name``, executed on its first attribute access."""
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _import_kalman() -> types.ModuleType:
    """``filterpy.kalman``, with :data:`_DEFERRED` deferred (module docstring)."""
    # plain import statements: rpo.fmus.requirements finds the FMU's requirements in them
    if any(name in sys.modules for name in ("filterpy", "filterpy.kalman", *_DEFERRED)):
        import filterpy.kalman

        return filterpy.kalman
    placeholders = {name: types.ModuleType(name, "placeholder (rpo.blocks.estimator._filterpy)") for name in _DEFERRED}
    placeholders["filterpy.stats"].logpdf = _logpdf
    sys.modules.update(placeholders)
    try:
        import filterpy.kalman
    finally:
        package = sys.modules.get("filterpy")
        for name, placeholder in placeholders.items():
            if sys.modules.get(name) is placeholder:
                del sys.modules[name]
            attr = name.rpartition(".")[2]
            if package is not None and getattr(package, attr, None) is placeholder:
                setattr(package, attr, _lazy(name))
    return filterpy.kalman


KalmanFilter = _import_kalman().KalmanFilter

__all__ = ["KalmanFilter"]
