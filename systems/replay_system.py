"""Recorded images in a system: ``replay.ssd``, a CG system on recorded pairs, the run's end.

* :func:`replay` builds ``systems/replay.ssd``: the replay camera and the
  estimator, open loop (a fixed image sequence cannot respond to control:
  ``docs/images.md``), the chaser's attitude fixed (a lab rig);
* :func:`replace_camera` turns any CG system into one that feeds the same
  estimator recorded pairs instead of rendering them (the plant still runs,
  so the estimator gets the attitude and thrust it had): a CG case rerun on
  exactly the same images after changing the estimator;
* :func:`prepare_replay` is what ``rpo run`` and ``rpo.run`` do before a run:
  an estimator fed by a replay component and given no ``calibration`` takes
  the replay's, and a replay with ``at_end="stop"`` ends the run after its
  last pair.
"""

from __future__ import annotations

from pathlib import Path

from rpo.blocks.replay.block import end_of_sequence
from rpo.blocks.replay.sequence import find_calibration
from rpo.fmus.build import DEFAULT_OUT
from rpo.systems.structure import SystemStructure

__all__ = ["REPLAY_FMU", "IMAGE_PORTS", "replay", "replace_camera", "prepare_replay"]

REPLAY_FMU = "RpoImageReplay.fmu"
IMAGE_PORTS = ("img_left", "img_right", "frame_count", "t_capture")


def replay(stop_time: float = 3600.0) -> SystemStructure:
    """Replay camera and estimator: a pose out of a folder of stereo pairs.

    Parameters
    ----------
    stop_time : float
        Upper bound of the run [s]; ``at_end="stop"`` ends it after the last pair.

    Returns
    -------
    SystemStructure
        The system written as ``systems/replay.ssd``; set ``replay.folder``.
    """
    s = SystemStructure("replay", base_step=0.1, stop_time=stop_time)
    rep = s.add("replay", DEFAULT_OUT / REPLAY_FMU, 0.5)
    est = s.add("estimator", DEFAULT_OUT / "RpoEstimator.fmu", 0.5)
    s.initialization_order = ["replay", "estimator"]
    for name, (value, note) in {
        "folder": ("", "the folder of stereo pairs (docs/images.md); give it on the command line: rpo run replay, set replay.folder=DIR"),
        "at_end": ("stop", "the run ends after the last pair (the stop time is an upper bound)"),
    }.items():
        rep.params[name], rep.notes[name] = value, note
    est.params["calibration"] = ""
    est.notes["calibration"] = "'' = the replay folder's calibration (rpo run fills it in; set it for other tools)"
    for name in IMAGE_PORTS:
        s.connect(f"replay.{name}", f"estimator.{name}")
    return s


def replace_camera(structure: SystemStructure, folder: str | Path, component: str = "camera") -> SystemStructure:
    """The same system with a replay of ``folder`` in place of its CG camera.

    Parameters
    ----------
    structure : SystemStructure
        A system with a camera component; changed in place and returned.
    folder : str or Path
        A replay folder (``rpo run --save-images`` wrote one).
    component : str
        The camera component; the replay takes its name, step and image
        connections, the connections into the camera (pose, Sun) are dropped.

    Returns
    -------
    SystemStructure
    """
    cam = structure.component(component)
    cam.fmu = cam.fmu.parent / REPLAY_FMU
    cam.params = {"folder": str(Path(folder).resolve()), "at_end": "hold"}
    cam.notes = {}
    structure.connections = [c for c in structure.connections if c.dst != component]
    return structure


def _replays(structure: SystemStructure) -> list:
    return [c for c in structure.components if Path(c.fmu).name == REPLAY_FMU]


def prepare_replay(structure: SystemStructure, stop_time: float | None) -> float | None:
    """Give estimators fed by a replay its calibration; the stop time after the last pair.

    Parameters
    ----------
    structure : SystemStructure
        The system to run; an estimator's empty ``calibration`` is set in place.
    stop_time : float or None
        The stop time asked for [s] (``None``: the system's).

    Returns
    -------
    float or None
        ``stop_time``, or earlier where a replay with ``at_end="stop"``
        has shown its last pair (one replay step after it).

    Raises
    ------
    SequenceError, CalibrationError
        A replay's folder or calibration is unusable (one line naming the file).
    """
    for rep in _replays(structure):
        params = {k: v for k, v in rep.params.items() if k in ("folder", "calibration", "at_end", "time_offset")}
        if not params.get("folder"):
            continue
        # absolute: the FMU resolves a relative folder against the process's current directory
        params["folder"] = rep.params["folder"] = str(Path(params["folder"]).resolve())
        calibration = params.get("calibration") or str(find_calibration(Path(params["folder"])))
        for conn in structure.connections:
            if conn.src == rep.name and conn.src_var == "img_left":
                est = structure.component(conn.dst)
                if not est.params.get("calibration"):
                    est.params["calibration"] = calibration
        end = end_of_sequence(params)
        if end is not None:
            t_end = end + structure.step_of(rep)
            limit = stop_time if stop_time is not None else structure.stop_time
            stop_time = t_end if limit is None else min(limit, t_end)
    return stop_time
