"""Write self-contained ``.fmu`` files for every rpo FMU.

Each FMU bundles the package ``rpo`` (``rpo.blocks``, ``rpo.renderer`` and
``rpo.fmus`` of this very build) in ``resources/rpo/`` (pythonfmu copies
project folders there), plus a ``requirements.txt`` for ``pythonfmu deploy``:
only the distributions that FMU's code imports, pinned to the versions of
this build (:mod:`rpo.fmus.requirements`). The model description gets its
units and initialised start values from the block (:mod:`rpo.fmus._describe`).
FMU scripts and classes have unique names (``rpo_<block>_fmu.py``), because
every pythonfmu FMU in one process shares one interpreter and ``sys.path``:
everything bundled sits under the one name ``rpo``, so another vendor's FMU
cannot shadow it, and the bundles are identical across FMUs of one build, so
whichever copy is imported first serves all of them.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from importlib import import_module
from pathlib import Path
from typing import Iterable, Sequence

from lxml import etree
from pythonfmu.builder import FmuBuilder

import rpo
from rpo.fmus.locations import fmu_dir
from rpo.fmus.requirements import requirements

REPO = Path(__file__).resolve().parent.parent
FMU_DIR = Path(__file__).resolve().parent
# where the shipped .ssd files point (``../build/fmus``); builds go to fmu_dir()
DEFAULT_OUT = REPO / "build" / "fmus"
# rpo subpackages an FMU needs at run time (rpo.systems is the master's side)
BUNDLED_SUBPACKAGES = ("blocks", "renderer", "fmus")


def fmu_scripts() -> list[Path]:
    """Every FMU script in ``fmus/`` (``rpo_*_fmu.py``)."""
    return sorted(FMU_DIR.glob("rpo_*_fmu.py"))


def build_fmu(script: Path, out_dir: Path | None = None, extra_files: Sequence[Path] = ()) -> Path:
    """Build one FMU from its script into ``out_dir`` (default :func:`fmu_dir`).

    ``extra_files`` are modules (or folders) outside ``rpo`` that the script
    imports, e.g. a user's own block beside its FMU script: pythonfmu bundles
    only the script and the named project files into ``resources/``.
    """
    out_dir = fmu_dir(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        req = Path(tmp) / "requirements.txt"
        req.write_text("\n".join(requirements(Path(script), extra_files)) + "\n")
        files = [req, _stage_rpo(Path(tmp)), *map(Path, extra_files)]
        return _stamp_guid(Path(FmuBuilder.build_FMU(script, dest=out_dir, project_files=files)))


def _stamp_guid(fmu: Path) -> Path:
    """Write the FMU's GUID into ``resources/guid.txt``.

    pythonfmu's library ignores the GUID ``fmi2Instantiate`` is given, so
    the master compares this stamp with ``modelDescription.xml`` instead
    (``rpo.systems.fmu_check``): an edited or swapped description is refused.
    """
    with zipfile.ZipFile(fmu) as archive:
        guid = etree.fromstring(archive.read("modelDescription.xml")).get("guid")
    with zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("resources/guid.txt", guid + "\n")
    return fmu


def _stage_rpo(tmp: Path) -> Path:
    """A clean copy of the ``rpo`` package (no caches, no master) under ``tmp/rpo``."""
    root = tmp / "rpo"
    root.mkdir()
    # the root modules (__init__, errors: the base every layer subclasses), not its folders
    for module in Path(rpo.__file__).parent.glob("*.py"):
        shutil.copy2(module, root / module.name)
    for sub in BUNDLED_SUBPACKAGES:
        # the installed package: a checkout (editable) and site-packages alike
        src = Path(import_module(f"rpo.{sub}").__file__).parent
        shutil.copytree(src, root / sub, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "build"))
    return root


def build_all(out_dir: Path | None = None, names: list[str] | None = None) -> list[Path]:
    """Build every FMU (or those whose script stem contains one of ``names``).

    ``out_dir`` defaults to :func:`~rpo.fmus.locations.fmu_dir`: ``build/fmus``
    in a checkout, the per-user cache when installed.
    """
    scripts = [s for s in fmu_scripts() if not names or any(n in s.stem for n in names)]
    return [build_fmu(s, out_dir) for s in scripts]


def ensure_built(fmus: Iterable[Path], out_dir: Path | None = None) -> list[Path]:
    """Build every FMU into ``out_dir`` if one of ``fmus`` there is missing or stale.

    Parameters
    ----------
    fmus : iterable of Path
        The ``.fmu`` files a system names; only those inside ``out_dir`` are
        the project's own (others are left alone).
    out_dir : Path, optional
        The project's FMU folder (default :func:`~rpo.fmus.locations.fmu_dir`).

    Returns
    -------
    list of Path
        The FMUs built (empty when everything was up to date).
    """
    folder = fmu_dir(out_dir).resolve()
    return build_all(folder) if stale_fmus(fmus, folder) else []


def stale_fmus(fmus: Iterable[Path], out_dir: Path | None = None) -> list[Path]:
    """The project's FMUs among ``fmus`` (those inside ``out_dir``) that are missing or older than the code.

    Parameters
    ----------
    fmus : iterable of Path
        The ``.fmu`` files a system names.
    out_dir : Path, optional
        The project's FMU folder (default :func:`~rpo.fmus.locations.fmu_dir`).
    """
    folder = fmu_dir(out_dir).resolve()
    newest = source_mtime()
    return [Path(f) for f in fmus if Path(f).parent.resolve() == folder
            and (not Path(f).is_file() or Path(f).stat().st_mtime < newest)]


def source_mtime() -> float:
    """Modification time of the newest file bundled into the FMUs."""
    roots = [Path(import_module(f"rpo.{sub}").__file__).parent for sub in BUNDLED_SUBPACKAGES]
    files = [*Path(rpo.__file__).parent.glob("*.py"), *(f for root in roots for f in root.rglob("*.py"))]
    return max(f.stat().st_mtime for f in files)
