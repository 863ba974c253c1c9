"""The campaigns shipped with the package: ``systems/campaigns/*.toml``.

``rpo campaign NAME`` takes a shipped name as well as a file, as ``rpo run``
does for systems; the files are package data, so this works from an
installed package too.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["shipped_campaigns", "campaign_file"]


def _folder() -> Path:
    return Path(str(resources.files("rpo.systems") / "campaigns"))


def shipped_campaigns() -> list[str]:
    """Names of the shipped campaigns (``proximity_dispersions``, ``estimator_envelope`` ...)."""
    return sorted(p.stem for p in _folder().glob("*.toml"))


def campaign_file(name_or_path: str | Path) -> Path:
    """The campaign file a command-line argument names.

    Parameters
    ----------
    name_or_path : str or Path
        An existing file, or the name of a shipped campaign.

    Returns
    -------
    Path
        The file; an unknown name comes back unchanged, for the loader's
        one-line error.
    """
    path = Path(name_or_path)
    if path.is_file() or path.suffix:
        return path
    shipped = _folder() / f"{path.name}.toml"
    return shipped if shipped.is_file() else path
