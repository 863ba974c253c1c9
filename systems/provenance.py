"""``run.json``: what a run was and where it ran, so that it can be repeated.

Every run with an output folder (``rpo run``, ``rpo.run(..., out=...)``)
writes ``<out>/run.json`` atomically before its first step: the command
line, every ``--set``/``--drop``/``--blackout``/``--seed`` value, the stop
time, output interval, algorithm and recorded variables; the system file and
its SHA-256; each FMU's file, GUID and SHA-256; package versions; the git
commit of the checkout the package runs from (``null`` when installed); the
start time (UTC) and the host. :func:`read_request` turns it back into a
:class:`RunRequest` for ``rpo run --again``, refusing a system file that has
changed since.
"""

from __future__ import annotations

import hashlib
import json
import platform
import shlex
import socket
import subprocess
import sys
import zipfile
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Sequence
from xml.etree.ElementTree import iterparse

from rpo.systems.errors import SystemStructureError
from rpo.systems.master.manipulators import Blackout, RandomDrops
from rpo.systems.outputs import write_atomic

__all__ = ["RUN_JSON", "RunRequest", "faults_of", "manipulators_of", "write_run_json", "read_request"]

RUN_JSON = "run.json"
FORMAT = 1  # bump when a field changes meaning
# what the run's numbers can depend on (missing ones are recorded as null)
PACKAGES = ("rpo-cosim", "fmpy", "pythonfmu", "numpy", "scipy", "opencv-python-headless", "numba",
            "trimesh", "embreex", "matplotlib", "lxml", "tqdm")


@dataclass(frozen=True)
class RunRequest:
    """What decides a run's results: enough to run it again.

    Parameters
    ----------
    system : str
        The system as named (a shipped name or a file).
    system_file : str or None
        The ``.ssd``/``.ssp`` file read (absolute); None for a structure
        built in Python (such a run cannot be repeated from ``run.json``).
    set : sequence of str
        ``COMP.VAR=VALUE`` texts (``--set``), parsed by the variable's type.
    set_values : dict
        ``"comp.var"`` -> value (``rpo.run(set=...)``), applied as given.
    drops : sequence of dict
        ``{"component", "fraction", "seed"}`` of each random drop.
    blackouts : sequence of dict
        ``{"component", "start", "stop"}`` of each blackout [s].
    seed : int
        ``--seed`` (the seed of the drops).
    stop_time, output_interval : float or None
        [s]; None: the system's stop time, every base step.
    algorithm : str
        ``gauss-seidel`` or ``jacobi``.
    output_variables : sequence of str or None
        Recorded variables or patterns; None: every output.
    fmu_dir : str or None
        ``--fmu-dir``; None: the default FMU folder.
    """

    system: str
    system_file: str | None
    set: Sequence[str] = ()
    set_values: dict = field(default_factory=dict)
    drops: Sequence[dict] = ()
    blackouts: Sequence[dict] = ()
    seed: int = 0
    stop_time: float | None = None
    output_interval: float | None = None
    algorithm: str = "gauss-seidel"
    output_variables: Sequence[str] | None = None
    fmu_dir: str | None = None


def faults_of(manipulators: Sequence[Any]) -> tuple[list[dict], list[dict], list[str]]:
    """Drops, blackouts and the reprs of any other manipulator (which ``--again`` cannot rebuild)."""
    drops, blackouts, other = [], [], []
    for m in manipulators:
        if type(m) is RandomDrops:
            drops.append({"component": m.component, "fraction": m.fraction, "seed": m.seed})
        elif type(m) is Blackout:
            blackouts.append({"component": m.component, "start": m.start, "stop": m.stop})
        else:
            other.append(repr(m))
    return drops, blackouts, other


def manipulators_of(request: RunRequest) -> list:
    """The fault injectors a request names, fresh (a drop sequence starts at its seed)."""
    return [*(RandomDrops(d["component"], float(d["fraction"]), seed=int(d["seed"])) for d in request.drops),
            *(Blackout(b["component"], float(b["start"]), float(b["stop"])) for b in request.blackouts)]


def write_run_json(folder: str | Path, request: RunRequest, structure: Any, argv: Sequence[str] | None = None,
                   unrepeatable: Sequence[str] = ()) -> Path:
    """Write ``<folder>/run.json`` atomically.

    Parameters
    ----------
    folder : str or Path
        The run's output folder (exists).
    request : RunRequest
        What the run was asked to do.
    structure : SystemStructure
        The loaded system: its components' FMU files are recorded.
    argv : sequence of str, optional
        The command line; default ``sys.argv`` (a Python program calling the API).
    unrepeatable : sequence of str
        Reprs of manipulators ``--again`` cannot rebuild (recorded, and
        ``--again`` refuses the file).

    Returns
    -------
    Path
        The file written.
    """
    argv = list(sys.argv if argv is None else argv)
    record = {
        "format": FORMAT,
        "command_line": shlex.join(argv),
        "argv": argv,
        "request": asdict(request),
        "unrepeatable_manipulators": list(unrepeatable),
        "system_sha256": _sha256(request.system_file) if request.system_file else None,
        "fmus": {c.name: _fmu_record(Path(c.fmu)) for c in structure.components},
        "packages": {p: _version(p) for p in PACKAGES},
        "python": platform.python_version(),
        "git": _git_state(),
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "host": socket.gethostname(),
        "platform": platform.platform(),
    }
    path = Path(folder) / RUN_JSON
    write_atomic(path, json.dumps(record, indent=2) + "\n")
    return path


def read_request(path: str | Path) -> RunRequest:
    """The request recorded in a ``run.json``, checked for repeatability.

    Parameters
    ----------
    path : str or Path
        A ``run.json`` (or the folder holding one).

    Returns
    -------
    RunRequest

    Raises
    ------
    SystemStructureError
        Not a readable ``run.json``; the run cannot be repeated (a structure
        built in Python, a custom manipulator); or the system file is gone or
        has changed since (its SHA-256 differs).
    """
    path = Path(path)
    path = path / RUN_JSON if path.is_dir() else path
    try:
        record = json.loads(path.read_text())
        known = {f.name for f in fields(RunRequest)}
        request = RunRequest(**{k: v for k, v in record["request"].items() if k in known})
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SystemStructureError(f"not a readable run.json: {exc}", str(path)) from None
    if record.get("unrepeatable_manipulators"):
        raise SystemStructureError(f"cannot repeat: the run had custom manipulators "
                                   f"{record['unrepeatable_manipulators']}", str(path))
    if request.system_file is None:
        raise SystemStructureError(f"cannot repeat: system {request.system!r} was a structure built in Python, "
                                   "not a file", str(path))
    if not Path(request.system_file).is_file():
        raise SystemStructureError(f"cannot repeat: system file {request.system_file} is gone", str(path))
    now = _sha256(request.system_file)
    if now != record.get("system_sha256"):
        raise SystemStructureError(f"cannot repeat: {request.system_file} changed since the run "
                                   f"(sha256 {now[:12]}... != {str(record.get('system_sha256'))[:12]}...)",
                                   str(path))
    return request


def changed_fmus(path: str | Path, structure: Any) -> list[str]:
    """Components whose FMU GUID differs from the one a ``run.json`` recorded (rebuilt since)."""
    path = Path(path)
    path = path / RUN_JSON if path.is_dir() else path
    then = json.loads(path.read_text()).get("fmus", {})
    return [c.name for c in structure.components
            if c.name in then and then[c.name].get("guid") != _fmu_record(Path(c.fmu))["guid"]]


def _sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _fmu_record(path: Path) -> dict:
    """File, GUID and SHA-256 of an FMU (GUID None where it cannot be read)."""
    guid = None
    try:
        with zipfile.ZipFile(path) as z, z.open("modelDescription.xml") as f:
            # the GUID is an attribute of the root element: stop at the first start tag
            for _, element in iterparse(f, events=("start",)):
                guid = element.get("guid")
                break
    except (OSError, KeyError, zipfile.BadZipFile, SyntaxError):
        pass
    return {"file": str(path.resolve()), "guid": guid, "sha256": _sha256(path) if path.is_file() else None}


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _git_state() -> dict | None:
    """Commit and dirtiness of the checkout the package runs from; None when installed."""
    from rpo.fmus.locations import REPO, in_checkout

    if not in_checkout():
        return None
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        status = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return {"commit": head.stdout.strip(), "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}
