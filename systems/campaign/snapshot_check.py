"""Does a campaign's FMU snapshot still match the rpo code that will run it?

A project FMU carries its modelDescription, but its Python slave imports the
installed ``rpo`` (pythonfmu shares one interpreter, and the host's package wins
on ``sys.path``). When the code has gained or moved a variable since the
snapshot was taken, the snapshot's value references point at other variables,
and a resumed run dies deep inside with "valueReference=65 is not of type
Integer". Comparing the snapshot's variables with a fresh build's names the
change instead, before any run starts.
"""

from __future__ import annotations

from pathlib import Path

from rpo.systems.campaign.errors import CampaignError

__all__ = ["interface", "check_snapshot"]


def interface(fmu: Path) -> dict[str, tuple[int, str, str]]:
    """Variable name -> (value reference, type, causality) of an FMU's modelDescription."""
    from rpo.systems.structure import variables  # the one reader of FMU variables (cached per file and mtime)

    return {name: (v.valueReference, v.type, v.causality) for name, v in variables(fmu).items()}


def _difference(old: dict, new: dict) -> str | None:
    """The first difference between two interfaces, in words (None: the same)."""
    added, removed = sorted(new.keys() - old.keys()), sorted(old.keys() - new.keys())
    if added:
        return f"variable {added[0]!r} is new in this rpo ({len(added)} new in all)"
    if removed:
        return f"variable {removed[0]!r} is gone from this rpo ({len(removed)} gone in all)"
    for name in sorted(old):
        if old[name] != new[name]:
            (vr0, t0, c0), (vr1, t1, c1) = old[name], new[name]
            return f"variable {name!r} was {t0} {c0} vr={vr0} and is now {t1} {c1} vr={vr1}"
    return None


def check_snapshot(snapshot: Path, built: Path) -> None:
    """Refuse a snapshot whose FMUs' variables differ from a fresh build's.

    Parameters
    ----------
    snapshot : Path
        The campaign's ``fmus/`` folder.
    built : Path
        The folder of FMUs just built from the installed code.

    Raises
    ------
    CampaignError
        Naming the FMU and its first differing variable.
    """
    for old in sorted(snapshot.glob("*.fmu")):
        new = built / old.name
        if not new.is_file():
            continue  # an FMU this code does not build (a user's own): nothing to compare
        change = _difference(interface(old), interface(new))
        if change:
            raise CampaignError(
                f"{old}: built from other rpo code than this one runs ({change}); the FMUs run the installed "
                f"rpo, so the snapshot's value references no longer fit: resume with the rpo version that "
                f"began the campaign, or --out another folder")
