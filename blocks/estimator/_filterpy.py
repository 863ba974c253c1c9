"""filterpy's ``KalmanFilter``, imported without ``scipy.stats``.

``import filterpy.kalman`` runs the package's ``__init__``, which imports
every filter; each does ``from filterpy.stats import logpdf``, and
``filterpy.stats`` imports ``scipy.stats`` at its top: about 0.4 s of the
estimator FMU's start-up, for a function that ``KalmanFilter`` calls only
when its ``log_likelihood`` is read (the estimator never reads it).

While ``filterpy.kalman`` is imported, ``filterpy.stats`` is a placeholder
whose ``logpdf`` imports the real module on its first call and hands over to
it. The placeholder leaves ``sys.modules`` right after, so any later
``import filterpy.stats`` gets the real module. When ``filterpy.kalman`` or
``filterpy.stats`` is already loaded, this is a plain import.
"""

from __future__ import annotations

import sys
import types
from typing import Any

_STATS = "filterpy.stats"


def _logpdf(*args: Any, **kwargs: Any) -> Any:
    """filterpy.stats.logpdf, imported on the first call."""
    import filterpy.stats

    return filterpy.stats.logpdf(*args, **kwargs)


def _import_kalman() -> types.ModuleType:
    """``filterpy.kalman``, with ``filterpy.stats`` deferred (module docstring)."""
    # plain import statements: rpo.fmus.requirements finds the FMU's requirements in them
    if "filterpy.kalman" in sys.modules or _STATS in sys.modules:
        import filterpy.kalman

        return filterpy.kalman
    placeholder = types.ModuleType(_STATS, "deferred filterpy.stats (rpo.blocks.estimator._filterpy)")
    placeholder.logpdf = _logpdf
    sys.modules[_STATS] = placeholder
    try:
        import filterpy.kalman
    finally:
        # only the placeholder goes: a real module someone imported meanwhile stays
        if sys.modules.get(_STATS) is placeholder:
            del sys.modules[_STATS]
        package = sys.modules.get("filterpy")
        if package is not None and getattr(package, "stats", None) is placeholder:
            delattr(package, "stats")
    return filterpy.kalman


KalmanFilter = _import_kalman().KalmanFilter

__all__ = ["KalmanFilter"]
