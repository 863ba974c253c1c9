"""Check an ``.fmu`` file before anything loads it.

A broken FMU must end in one line naming the file, not in a traceback from
deep inside FMPy, and never reach ``fmi2Instantiate``: a pythonfmu FMU whose
``resources/`` are missing crashes the process there (segfault, no message).
:func:`check_fmu` reads the archive once and lists every problem found:

- it is a zip whose members pass their CRC check;
- ``modelDescription.xml`` is there and valid (FMPy's schema check), FMI 2.0,
  with a co-simulation interface and a GUID;
- the binary ``binaries/<platform>/<modelIdentifier><ext>`` exists, so the
  modelIdentifier names the library that will be loaded;
- a pythonfmu FMU has ``resources/slavemodule.txt`` and the script it names;
- where the build stamped the GUID into ``resources/`` (:data:`GUID_STAMP`),
  the model description's GUID matches it: pythonfmu's library does not
  check the GUID it is given, so this is where a swapped or edited
  ``modelDescription.xml`` is caught.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from rpo.systems.archives import check_archive
from rpo.systems.errors import FmuFileError

__all__ = ["GUID_STAMP", "check_fmu"]

GUID_STAMP = "resources/guid.txt"  # written by rpo.fmus.build: the GUID the build generated
_SLAVE_MODULE = "resources/slavemodule.txt"  # pythonfmu: the module its library imports


def check_fmu(path: str | Path) -> ModelDescription:
    """Validate an FMU archive and return its model description.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.

    Returns
    -------
    fmpy.model_description.ModelDescription

    Raises
    ------
    FmuFileError
        One line naming the file and every problem found.
    """
    path = Path(path)
    if not path.is_file():
        what = "a folder, not an .fmu file" if path.is_dir() else "file not found"
        raise FmuFileError(f"{what}: {path}", path.name)
    try:
        with zipfile.ZipFile(path) as archive:
            return _check_archive(path, archive)
    except zipfile.BadZipFile as exc:
        raise FmuFileError(f"not an FMU (an .fmu is a zip archive): {_first_line(exc)}", path.name) from None
    except (OSError, EOFError, RuntimeError) as exc:  # zipfile raises these for truncated or odd archives
        raise FmuFileError(f"corrupt archive: {_first_line(exc)}", path.name) from None


def _check_archive(path: Path, archive: zipfile.ZipFile) -> ModelDescription:
    names = set(archive.namelist())
    check_archive(archive, path.name)  # size limits first: testzip would inflate a zip bomb in full
    bad = archive.testzip()  # CRC of every member: a truncated or flipped byte shows here
    if bad is not None:
        raise FmuFileError(f"corrupt archive: member {bad} fails its CRC check", path.name)
    if "modelDescription.xml" not in names:
        raise FmuFileError("not an FMU: no modelDescription.xml in the archive", path.name)
    try:
        md = read_model_description(str(path), validate=True)
    except Exception as exc:  # noqa: BLE001 - FMPy raises bare/lxml/validation errors for a bad file
        raise FmuFileError(f"invalid modelDescription.xml: {_first_line(exc)}", path.name) from None
    problems = []
    if md.fmiVersion != "2.0":
        problems.append(f"FMI version {md.fmiVersion!r}, this master runs FMI 2.0")
    if md.coSimulation is None:
        problems.append("no CoSimulation interface (a model-exchange-only FMU)")
    if not (md.guid or "").strip():
        problems.append("empty guid in modelDescription.xml")
    if md.coSimulation is not None:
        problems.extend(_binary_problems(md.coSimulation.modelIdentifier, names))
    if (md.generationTool or "").startswith("PythonFMU"):
        problems.extend(_pythonfmu_problems(archive, names))
    if GUID_STAMP in names:
        stamp = archive.read(GUID_STAMP).decode("utf-8", "replace").strip()
        if stamp != md.guid:
            problems.append(f"guid {md.guid!r} in modelDescription.xml does not match the build's {stamp!r}")
    if problems:
        raise FmuFileError(problems, path.name)
    return md


def _binary_problems(model_identifier: str, names: set[str]) -> list[str]:
    folder = f"binaries/{fmpy.platform}/"
    wanted = f"{folder}{model_identifier}{fmpy.sharedLibraryExtension}"
    if wanted in names:
        return []
    present = sorted(n[len(folder):] for n in names if n.startswith(folder) and not n.endswith("/"))
    return [f"no binary {wanted} for this platform (modelIdentifier {model_identifier!r}; "
            f"{folder} holds {', '.join(present) if present else 'nothing'})"]


def _pythonfmu_problems(archive: zipfile.ZipFile, names: set[str]) -> list[str]:
    if _SLAVE_MODULE not in names:
        return [f"pythonfmu FMU without {_SLAVE_MODULE} (its resources/ are missing)"]
    module = archive.read(_SLAVE_MODULE).decode("utf-8", "replace").strip()
    script = f"resources/{module}.py"
    return [] if script in names else [f"pythonfmu FMU without its script {script}"]


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]
