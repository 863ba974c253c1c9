"""``rpo animate OUT_DIR``: the relative motion in {T} beside the camera's left image, as a GIF.

The images are rendered again from the recorded pose (``dynamics.r_CT_C``,
``q_TC``, ``sun_C`` in ``results.csv``) with the project's renderer, at the
camera's capture times when the run had a camera (else at evenly spread
sample times): cheaper than keeping every image during a run, and it works
on any finished run, ``truth_loop`` and ``free_drift`` included. With the
camera's parameters of the run (``--system``) and its frame numbers the
pictures are the ones the estimator saw, noise included.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rpo.errors import RpoError
from rpo.systems.reports.common import vector
from rpo.systems.reports.relative import chaser_in_T

POSE = ("dynamics.r_CT_C[1]", "dynamics.q_TC[1]", "dynamics.sun_C[1]")


class AnimationError(RpoError, ValueError):
    """A run folder or option ``rpo animate`` cannot use."""


@dataclass(frozen=True)
class AnimationOptions:
    """What ``rpo animate`` writes.

    Attributes
    ----------
    frames : int
        Most frames in the animation (>= 1); fewer when the run has fewer captures.
    fps : float
        Frames per second of the GIF (> 0).
    camera : dict
        Camera parameters (``width``, ``height``, ``hfov_deg``, ``baseline``,
        ``exposure``, ``noise``, ``seed``, ``target``, ``target_scale``);
        missing ones take the camera block's defaults.
    """

    frames: int = 60
    fps: float = 6.0
    camera: dict | None = None

    def __post_init__(self) -> None:
        if int(self.frames) != self.frames or self.frames < 1:
            raise AnimationError(f"rpo animate: --frames must be an integer >= 1, got {self.frames!r}")
        if not self.fps > 0:
            raise AnimationError(f"rpo animate: --fps must be > 0, got {self.fps!r}")


def frame_indices(samples: np.ndarray, n: int) -> np.ndarray:
    """Sample indices of the frames: ``n`` capture times spread evenly over the run.

    Parameters
    ----------
    samples : structured ndarray
        Recorded results; ``camera.frame_count`` marks the captures when present.
    n : int
        Most frames.

    Returns
    -------
    ndarray of int
        Increasing sample indices, at most ``n``.
    """
    if "camera.frame_count" in samples.dtype.names:
        count = samples["camera.frame_count"]
        # the camera renders at the start of its step from the inputs of that sample
        captures = np.concatenate([[0], np.flatnonzero(np.diff(count) > 0)])
    else:
        captures = np.arange(len(samples))
    pick = np.unique(np.round(np.linspace(0, len(captures) - 1, min(n, len(captures)))).astype(int))
    return captures[pick]


def animate(out_dir: str | Path, path: str | Path | None = None,
            options: AnimationOptions = AnimationOptions()) -> Path:
    """Write the animation of a finished run.

    Parameters
    ----------
    out_dir : str or Path
        A run's output folder with ``results.csv`` (the dynamics' outputs recorded).
    path : str or Path, optional
        The GIF to write; default ``out_dir/animation.gif``.
    options : AnimationOptions
        Frame count, frame rate, camera parameters.

    Returns
    -------
    Path
        The GIF written.

    Raises
    ------
    AnimationError
        No ``results.csv``, or one without the dynamics' pose.
    """
    from rpo.systems.master.observers import read_results

    out_dir = Path(out_dir)
    csv = out_dir / "results.csv"
    if not csv.is_file():
        raise AnimationError(f"rpo animate: {csv} not found (give the output folder of an rpo run)")
    samples = read_results(csv)
    missing = [c for c in POSE if c not in samples.dtype.names]
    if missing:
        raise AnimationError(f"rpo animate: {csv} has no columns {missing} (record the dynamics' outputs)")
    path = Path(path) if path is not None else out_dir / "animation.gif"
    index = frame_indices(samples, options.frames)
    images = _render(samples, index, dict(options.camera or {}))
    _write_gif(samples, index, images, path, options.fps)
    return path


def _render(samples: np.ndarray, index: np.ndarray, camera: dict) -> list[tuple[np.ndarray, bool]]:
    """The left image at each frame's sample, rendered from the recorded pose, and whether the target is in view."""
    from rpo.blocks.scene.rig import StereoRig
    from rpo.blocks.scene.target import target_from_spec
    from rpo.renderer.lighting import Sensor
    from rpo.renderer.render import Renderer

    rig = StereoRig(int(camera.get("width", 640)), int(camera.get("height", 480)),
                    float(camera.get("hfov_deg", 35.0)), float(camera.get("baseline", 0.4)))
    sensor = Sensor(exposure=float(camera.get("exposure", 0.9)), read_noise=float(camera.get("noise", 1.0)),
                    seed=int(camera.get("seed", 0)))
    renderer = Renderer(target_from_spec(str(camera.get("target", "")), float(camera.get("target_scale", 1.0))),
                        rig, sensor)
    r, q, sun = (vector(samples, "dynamics.r_CT_C"), vector(samples, "dynamics.q_TC", 4),
                 vector(samples, "dynamics.sun_C"))
    frames = samples["camera.frame_count"] if "camera.frame_count" in samples.dtype.names else None
    out = []
    for k, i in enumerate(index):
        f = renderer.render(r[i], q[i], sun[i], frame=int(frames[i]) if frames is not None else k)
        out.append((f.left, bool(f.in_fov)))
    return out


def _path_axes(fig, samples: np.ndarray, r_T: np.ndarray, every: int):
    """The 3-D panel at equal scale; returns the axes, the trail line and the current-position marker."""
    from matplotlib.ticker import MaxNLocator

    ax = fig.add_subplot(1, 2, 1, projection="3d")
    if "controller.r_req_T[1]" in samples.dtype.names:
        ax.plot(*vector(samples, "controller.r_req_T")[::every].T, "k--", lw=0.8, label="reference r_req_T")
    ax.scatter([0], [0], [0], c="r", marker="s", s=30, label="target centre")
    trail, = ax.plot([], [], [], "C0", lw=1.2, label="chaser (truth)")
    now, = ax.plot([], [], [], "o", c="C0", ms=6)
    _cube(ax, np.vstack([r_T, np.zeros((1, 3))]))
    ax.set_aspect("equal")  # equal scale: the path as it is in space
    ax.set_xlabel("X_T [m]"), ax.set_ylabel("Y_T [m]"), ax.set_zlabel("Z_T [m]")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))  # readable ticks on a small panel
    ax.tick_params(labelsize=7)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("chaser relative to the target, in {T}", fontsize=9)
    return ax, trail, now


def _write_gif(samples: np.ndarray, index: np.ndarray, images: list, path: Path, fps: float) -> None:
    """Draw the frames (path in {T} | left image) and save them with PillowWriter, atomically."""
    from rpo.systems.reports.common import figure

    plt = figure()
    from matplotlib.animation import PillowWriter

    t, r_T = samples["time"], chaser_in_T(samples)
    every = max(1, len(t) // 1500)  # ~1500 points a line: drawing 10^4-point 3-D lines 60 times costs minutes
    fig = plt.figure(figsize=(10, 4.6))
    _, trail, now = _path_axes(fig, samples, r_T, every)
    img_ax = fig.add_subplot(1, 2, 2)
    shown = img_ax.imshow(images[0][0], cmap="gray", vmin=0, vmax=255)
    img_ax.set_xlabel("u [px]"), img_ax.set_ylabel("v [px]")
    title = fig.suptitle("", fontsize=11)
    fig.tight_layout()

    def draw(k: int) -> None:
        i = index[k]
        path_T = np.vstack([r_T[: i + 1 : every], r_T[i]])
        trail.set_data_3d(path_T[:, 0], path_T[:, 1], path_T[:, 2])
        now.set_data_3d(r_T[i : i + 1, 0], r_T[i : i + 1, 1], r_T[i : i + 1, 2])
        shown.set_data(images[k][0])
        note = "" if images[k][1] else ", target out of view"
        img_ax.set_title(f"left camera image (re-rendered), frame {k + 1}/{len(index)}{note}", fontsize=9)
        x, y, z = r_T[i]
        title.set_text(f"t = {t[i]:.0f} s: chaser at X_T = {x:.2f} m, Y_T = {y:.2f} m, Z_T = {z:.2f} m")

    path.parent.mkdir(parents=True, exist_ok=True)
    scratch = path.with_name(f".{path.name}.{os.getpid()}.tmp.gif")
    writer = PillowWriter(fps=fps)
    try:  # written beside, then renamed: a reader sees the old GIF or the whole new one
        # the writer driven by hand: one draw per frame (FuncAnimation draws each frame three times)
        with writer.saving(fig, scratch, dpi=80):
            for k in range(len(index)):
                draw(k)
                writer.grab_frame()
        os.replace(scratch, path)
    finally:
        scratch.unlink(missing_ok=True)
        plt.close(fig)


def _cube(ax, points: np.ndarray) -> None:
    """The same span on the three axes of a 3-D plot, holding ``points``."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    half = 0.55 * max(float(np.max(hi - lo)), 1.0)  # 10 % margin; 1 m at least for a still chaser
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), 0.5 * (lo + hi)):
        set_lim(c - half, c + half)


def camera_params(system_file: str | Path) -> dict:
    """Camera parameters of a system file (``{}`` for a system without a camera).

    Parameters
    ----------
    system_file : str or Path
        An ``.ssd`` or ``.ssp`` file (the CLI resolves shipped names).

    Returns
    -------
    dict
        The ``camera`` component's parameter values by name.
    """
    from rpo.systems.ssp import read_system

    structure = read_system(Path(system_file))
    cams = [c for c in structure.components if c.name == "camera"]
    return dict(cams[0].params) if cams else {}
