"""The Python API: run a system, load one, build the FMUs, export an ``.ssp``.

Re-exported lazily by the root package, so ``import rpo`` stays cheap::

    import rpo
    result = rpo.run("truth_loop", stop_time=200.0, set={"controller.k_p": 0.08})
    result.summary["wall_time"], result.summary_units["wall_time"], result.samples["dynamics.r_TC_H[2]"][-1]

Everything the command line does goes through the same master
(:func:`rpo.systems.master.run.simulate_system`) with one
:class:`~rpo.systems.master.options.RunOptions`; see ``docs/python-api.md``.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import sys
import tempfile
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from rpo.errors import RpoError
from rpo.fmus.locations import SHIPPED_FMU_DIR, fmu_dir as _fmu_dir
from rpo.systems.errors import SystemStructureError
from rpo.systems.master.options import RunOptions
from rpo.systems.kernel_cache import mark_warm
from rpo.systems.kernel_warmup import warm_cold_kernels
from rpo.systems.outputs import claim
from rpo.systems.structure import SystemStructure, vector_elements

__all__ = ["Result", "run", "load_system", "build_fmus", "export", "shipped_systems", "ReportError"]


class ReportError(RpoError, RuntimeError):
    """A scenario report failed after the run (the results are kept)."""


class MissingDependencyError(RpoError, ImportError):
    """An optional package a call needs is not installed."""


class UnknownFmuError(RpoError, ValueError):
    """A name given to :func:`build_fmus` matches none of the project's FMUs."""


@dataclass(frozen=True)
class Result:
    """What :func:`run` gives back.

    Attributes
    ----------
    system : str
        The system's name.
    samples : ndarray
        Structured array: ``time`` [s] and one float column per recorded
        ``"component.variable"`` (vectors as ``name[1]``, ``name[2]`` ...).
        With ``out`` the samples are the CSV writer's copy of the rows, up
        to 16 MiB of them; a longer run keeps none in memory and reads them
        back from ``results.csv`` on first use (an ``OutputError`` if another
        run has replaced the file since).
    summary : dict
        The scenario report's summary values by snake_case key
        (``summary.json``'s ``values``) where the system has a report, else
        ``simulated_time``, ``wall_time`` and ``real_time_factor``.
    csv_path : Path or None
        ``results.csv`` when ``out`` was given.
    out_dir : Path or None
        The output folder (``results.csv``, ``summary.*``, figures).
    wall_time : float
        Wall-clock time of the master loop [s].
    sim_time : float
        Simulated time [s].
    steps : dict
        Steps taken per component.
    summary_units : dict
        Unit of each ``summary`` value (``"m"``, ``"deg"``, ``"1"``).
    """

    system: str
    # the samples, or a function that reads them (from results.csv: not held in memory during the run)
    _samples: Any = field(repr=False, compare=False)
    summary: dict = field(default_factory=dict)
    csv_path: Path | None = None
    out_dir: Path | None = None
    wall_time: float = 0.0
    sim_time: float = 0.0
    steps: dict = field(default_factory=dict)
    summary_units: dict = field(default_factory=dict)

    @property
    def samples(self) -> np.ndarray:
        """The structured array of the results (the writer's copy, or read from ``results.csv`` on first use)."""
        if callable(self._samples):
            object.__setattr__(self, "_samples", self._samples())  # frozen: cache once
        return self._samples

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self.samples["time"]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    def column(self, name: str) -> np.ndarray:
        """One recorded variable: ``(N,)``, or ``(N, n)`` for a vector base name.

        Parameters
        ----------
        name : str
            ``"component.variable"``, e.g. ``"dynamics.r_TC_H[2]"`` or
            ``"dynamics.r_TC_H"`` (all elements).

        Raises
        ------
        KeyError
            No such column; the message lists a few that exist.
        """
        names = self.samples.dtype.names
        if name in names:
            return self.samples[name]
        elements = vector_elements(dict.fromkeys(names), name)
        if not elements:
            raise KeyError(f"{name!r} is not recorded in {self.system} (columns: {', '.join(names[:6])} ...)")
        return np.column_stack([self.samples[e] for e in elements])

    def to_dataframe(self):
        """The samples as a pandas DataFrame indexed by ``time`` [s].

        Raises
        ------
        MissingDependencyError
            pandas is not installed (it is optional).
        """
        try:
            import pandas as pd
        except ImportError:
            raise MissingDependencyError("Result.to_dataframe needs pandas: pip install pandas") from None
        return pd.DataFrame(self.samples).set_index("time")


def shipped_systems() -> list[str]:
    """Names of the systems shipped with the package (``proximity``, ...)."""
    return sorted(p.name[:-4] for p in resources.files("rpo.systems").iterdir() if p.name.endswith(".ssd"))


def load_system(system: str | Path | SystemStructure, fmu_dir: str | Path | None = None,
                build: bool = True) -> SystemStructure:
    """Load a system ready to run, its project FMUs built.

    Parameters
    ----------
    system : str, Path or SystemStructure
        A shipped system's name (``"proximity"``, see :func:`shipped_systems`),
        an ``.ssd``/``.ssp`` file, or a structure (copied, never changed).
    fmu_dir : str or Path, optional
        Where the project's FMUs are built and loaded from; default
        :func:`rpo.fmus.locations.fmu_dir` (``build/fmus`` in a checkout,
        the per-user cache when installed).
    build : bool
        Build the project's FMUs when missing or older than the code.

    Returns
    -------
    SystemStructure
        Components that name the shipped ``build/fmus/`` folder point to
        ``fmu_dir`` instead; other FMUs are left where they are.

    Raises
    ------
    SystemStructureError
        No such file or shipped system, or the file is not a valid system.
    """
    from rpo.systems.ssp import read_system

    if isinstance(system, SystemStructure):
        structure = copy.deepcopy(system)
    else:
        structure = read_system(_system_path(system))
    folder = _fmu_dir(fmu_dir)
    for comp in structure.components:
        # the shipped files say ../build/fmus/X.fmu: the project's own FMUs, wherever built
        if comp.fmu.parent.resolve() == SHIPPED_FMU_DIR.resolve():
            comp.fmu = folder / comp.fmu.name
    if build:
        from rpo.fmus.build import ensure_built

        ensure_built([c.fmu for c in structure.components], folder)
    return structure


def _system_path(system: str | Path) -> Path:
    path = Path(system)
    if path.is_file():
        return path
    name = str(system)
    if path.suffix == "" and name in shipped_systems():
        ref = resources.files("rpo.systems").joinpath(f"{name}.ssd")
        return Path(str(ref))  # a plain install: the package is a folder on disk
    raise SystemStructureError(f"no system file or shipped system named {name!r} "
                               f"(shipped: {', '.join(shipped_systems())})", "load_system")


def run(system: str | Path | SystemStructure, stop_time: float | None = None,
        set: Mapping[str, Any] | None = None, out: str | Path | None = None,  # noqa: A002 - the documented name
        observers: Iterable[Any] = (), **options: Any) -> Result:
    """Run a system with the project's master and return its results.

    Parameters
    ----------
    system : str, Path or SystemStructure
        A shipped system's name, an ``.ssd``/``.ssp`` file or a structure
        (see :func:`load_system`; a structure passed in is not changed).
    stop_time : float, optional
        End time [s]; default the system's own.
    set : mapping, optional
        Parameter values by ``"component.variable"``; a sequence value sets a
        vector's elements (``{"dynamics.r_TC_H0": [0, 18, 0]}``) [SI units].
    out : str or Path, optional
        Folder for ``run.json`` (what was run, for ``rpo run --again``),
        ``results.csv`` (streamed), ``summary.txt``/``.json`` and the
        report's figures; default: nothing written to disk.
    observers : iterable of Observer
        Extra observers of the run (they only watch).
    **options
        Other :class:`~rpo.systems.master.options.RunOptions` fields:
        ``output_interval`` [s], ``record``, ``algorithm``, ``progress``,
        ``manipulators``; and ``report=False`` to skip the scenario report,
        ``fmu_dir`` to build and load the FMUs elsewhere, ``save_images=DIR``
        to write every camera pair as a replay folder (``docs/images.md``), and
        ``warm_kernels=False`` to let the run compile a cold kernel cache itself
        (no helper processes: a campaign's workers already use every core).

    Returns
    -------
    Result

    Raises
    ------
    SystemStructureError
        Unknown system, option, parameter or variable (checked before running).
    FmuStepError
        An FMU failed; with ``out`` the samples so far are in ``results.csv``.
    ReportError
        The run finished but its report failed.
    """
    from rpo.systems.master.run import simulate_system

    want_report, fmu_dir = options.pop("report", True), options.pop("fmu_dir", None)
    warm_kernels = options.pop("warm_kernels", True)
    save_images = options.pop("save_images", None)
    unknown = sorted(k for k in options if k not in _RUN_OPTION_NAMES)
    if unknown:  # before any FMU is built
        raise SystemStructureError(f"unknown run option(s) {unknown} (known: {sorted(_RUN_OPTION_NAMES)})",
                                   "rpo.run")
    from rpo.fmus.build import ensure_built

    structure = load_system(system, fmu_dir=fmu_dir, build=False)
    fmus = [c.fmu for c in structure.components]
    # a build instantiates every block, which compiles its kernels: otherwise a cold cache is
    # compiled on both cores first, as by `rpo run` (said only with progress)
    if not ensure_built(fmus, _fmu_dir(fmu_dir)) and warm_kernels:
        warm_cold_kernels(fmus, (lambda line: print(line, file=sys.stderr)) if options.get("progress") else None)
    _apply(structure, set or {})
    stop_time, savers = _replay_and_images(structure, stop_time, save_images)
    report = scenario_report(structure.name) if want_report else None
    watchers = report.observers(structure) if report else []
    out_dir = Path(out) if out is not None else None
    run_options = RunOptions(stop_time=stop_time, out_dir=out_dir, observers=(*watchers, *observers, *savers),
                             **options)
    # the folder is held over the run and its report: no other run replaces results.csv meanwhile
    with claim(out_dir) if out_dir is not None else contextlib.nullcontext():
        if out_dir is not None:
            _record_run(system, structure, set or {}, fmu_dir, run_options)
        raw = simulate_system(structure, run_options)
        mark_warm([c.fmu for c in structure.components])  # the command line's first-run message (kernel_cache.py)
        summary = {"values": {"simulated_time": raw.sim_time, "wall_time": raw.wall_time,
                              "real_time_factor": raw.real_time_factor},
                   "units": {"simulated_time": "s", "wall_time": "s", "real_time_factor": "1"}}
        if report is not None:
            summary = _write_report(report, structure, raw, out_dir, watchers)
    return Result(structure.name, lambda: raw.samples, summary.get("values", {}), raw.csv_path, out_dir,
                  raw.wall_time, raw.sim_time, dict(raw.steps), summary.get("units", {}))


def _record_run(system, structure: SystemStructure, values: Mapping[str, Any], fmu_dir, options: RunOptions) -> None:
    """``run.json`` of an API run (the same record as ``rpo run`` writes)."""
    from rpo.systems import provenance

    drops, blackouts, other = provenance.faults_of(options.manipulators)
    built = isinstance(system, SystemStructure)  # no file to repeat it from
    request = provenance.RunRequest(
        system=structure.name if built else str(system),
        system_file=None if built else str(_system_path(system).resolve()),
        set_values={k: np.asarray(v).tolist() for k, v in values.items()},  # numpy values as plain JSON
        drops=drops, blackouts=blackouts, seed=drops[0]["seed"] if drops else 0, stop_time=options.stop_time,
        output_interval=options.output_interval, algorithm=options.algorithm,
        output_variables=list(options.record) if options.record is not None else None,
        fmu_dir=str(Path(fmu_dir).resolve()) if fmu_dir is not None else None)
    provenance.write_run_json(options.out_dir, request, structure, unrepeatable=other)


def _replay_and_images(structure: SystemStructure, stop_time, save_images) -> tuple[float | None, list]:
    """A replay's calibration and end (:func:`rpo.systems.replay_system.prepare_replay`), the image saver."""
    from rpo.systems.images_out import ImageSaver
    from rpo.systems.replay_system import prepare_replay

    savers = []
    if save_images is not None:
        cameras = [c.name for c in structure.components if Path(c.fmu).name == "RpoCamera.fmu"]
        if not cameras:
            raise SystemStructureError("save_images: the system has no CG camera (RpoCamera) component", structure.name)
        savers.append(ImageSaver(save_images, cameras[0]))
    return prepare_replay(structure, stop_time), savers


# RunOptions fields a caller may pass through run(**options); run() sets the others itself
_RUN_OPTION_NAMES = {f.name for f in fields(RunOptions)} - {"stop_time", "out_dir", "observers"}


def scenario_report(system_name: str):
    """The report registered for a system name, or None (the one import site of the registry)."""
    from rpo.systems.reports.registry import report_for

    return report_for(system_name)


def _write_report(report, structure: SystemStructure, raw, out_dir: Path | None, watchers) -> dict:
    """Write the report (into a scratch folder without ``out``) and read its summary back."""
    with tempfile.TemporaryDirectory(prefix="rpo-report-") as scratch:
        folder = out_dir if out_dir is not None else Path(scratch)
        try:
            # the report prints its summary for the command line; the API returns it instead
            with contextlib.redirect_stdout(io.StringIO()):
                report.write(structure, raw, folder, watchers)
        except Exception as exc:  # noqa: BLE001 - name the report, keep the results
            raise ReportError(f"{structure.name}: the report failed ({type(exc).__name__}: {exc}); "
                              f"results in {raw.csv_path or 'memory only'}") from exc
        path = folder / "summary.json"
        return json.loads(path.read_text()) if path.is_file() else {}  # {"values": ..., "units": ...}


def _apply(structure: SystemStructure, values: Mapping[str, Any]) -> None:
    for target, value in values.items():
        if isinstance(value, (list, tuple, np.ndarray)):
            structure.set_vector(target, np.asarray(value).ravel().tolist())  # length checked
        else:
            structure.set(target, value.item() if isinstance(value, np.generic) else value)


def build_fmus(out: str | Path | None = None, names: Iterable[str] | None = None) -> list[Path]:
    """Build the project's FMUs.

    Parameters
    ----------
    out : str or Path, optional
        Output folder; default :func:`rpo.fmus.locations.fmu_dir`.
    names : iterable of str, optional
        Only FMUs whose script name contains one of these (``"dynamics"``).

    Returns
    -------
    list of Path
        The ``.fmu`` files written.

    Raises
    ------
    UnknownFmuError
        A name matches no FMU script (nothing is built).
    """
    from rpo.fmus.build import build_all, fmu_scripts

    names = list(names) if names else None
    stems = [s.stem for s in fmu_scripts()]
    known = [s.removeprefix("rpo_").removesuffix("_fmu") for s in stems]
    unknown = [n for n in names or () if not any(n in stem for stem in stems)]  # as build_all selects
    if unknown:  # before anything is built: "rpo build NoSuch" used to build nothing and succeed
        raise UnknownFmuError(f"rpo build: no FMU named {', '.join(map(repr, unknown))} "
                              f"(the FMUs: {', '.join(known)})")
    return build_all(_fmu_dir(out), names)


def export(system: str | Path | SystemStructure, out: str | Path,
           set: Mapping[str, Any] | None = None) -> Path:  # noqa: A002 - same name as in run()
    """Write a self-contained ``.ssp``: the system with its FMUs inside.

    Parameters
    ----------
    system : str, Path or SystemStructure
        As for :func:`load_system`.
    out : str or Path
        The archive to write (``.ssp``); its folder is created.
    set : mapping, optional
        Parameter values baked into the archive, as for :func:`run`.

    Returns
    -------
    Path
        The archive: ``SystemStructure.ssd`` naming ``resources/X.fmu``, and
        the FMUs; it runs in this master (:func:`run`) and in libcosim.
    """
    from rpo.systems.ssp import write_ssp

    out = Path(out)
    if out.suffix.lower() != ".ssp":
        raise SystemStructureError(f"export writes an .ssp archive, got {out.name!r}", "rpo.export")
    structure = load_system(system)
    _apply(structure, set or {})
    structure.validate()
    from rpo.systems.master.checks import check_out_dir

    check_out_dir(out.parent)  # a file or an unwritable place: one line, not a traceback
    try:
        return write_ssp(structure, out)
    except OSError as exc:  # e.g. a folder where the archive should go, a full disk
        raise SystemStructureError(f"cannot write {out}: {exc.strerror or exc}", "rpo.export") from None

