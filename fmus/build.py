"""Write self-contained ``.fmu`` files for every rpo FMU.

Each FMU bundles the packages ``blocks``, ``renderer`` and ``fmus`` of this
very build in ``resources/`` (pythonfmu copies project folders there), plus a
``requirements.txt`` for ``pythonfmu deploy``. FMU scripts and classes have
unique names (``rpo_<block>_fmu.py``), because every pythonfmu FMU in one
process shares one interpreter and ``sys.path``: the bundled packages are
identical across FMUs of one build, so whichever copy is imported first serves
all of them.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

REPO = Path(__file__).resolve().parent.parent
FMU_DIR = Path(__file__).resolve().parent
DEFAULT_OUT = REPO / "build" / "fmus"
BUNDLED_PACKAGES = ("blocks", "renderer", "fmus")
REQUIREMENTS = ("numpy", "scipy", "opencv-python-headless", "trimesh", "filterpy", "embreex", "numba")


def fmu_scripts() -> list[Path]:
    """Every FMU script in ``fmus/`` (``rpo_*_fmu.py``)."""
    return sorted(FMU_DIR.glob("rpo_*_fmu.py"))


def build_fmu(script: Path, out_dir: Path = DEFAULT_OUT) -> Path:
    """Build one FMU from its script; returns the ``.fmu`` path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        req = Path(tmp) / "requirements.txt"
        req.write_text("\n".join(REQUIREMENTS) + "\n")
        project = [req]
        for pkg in BUNDLED_PACKAGES:
            if (REPO / pkg).is_dir():
                # stage a clean copy: no __pycache__ or editor files in the FMU
                dest = Path(tmp) / pkg
                shutil.copytree(REPO / pkg, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "build"))
                project.append(dest)
        return Path(FmuBuilder.build_FMU(script, dest=out_dir, project_files=project))


def build_all(out_dir: Path = DEFAULT_OUT, names: list[str] | None = None) -> list[Path]:
    """Build every FMU (or those whose script stem contains one of ``names``)."""
    scripts = [s for s in fmu_scripts() if not names or any(n in s.stem for n in names)]
    return [build_fmu(s, out_dir) for s in scripts]
