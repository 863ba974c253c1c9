"""Reports of the shipped systems (registered with :mod:`rpo.systems.reports`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rpo.systems.reports import register


def vector(samples: np.ndarray, name: str, n: int = 3) -> np.ndarray:
    """Columns ``name[1..n]`` of a result as an ``(N, n)`` array."""
    return np.column_stack([samples[f"{name}[{i}]"] for i in range(1, n + 1)])


def reliable_count(samples: np.ndarray) -> int:
    """Images the estimator classified reliable.

    ``meas_reliable`` holds the class of the last processed image: read it
    where ``images_processed`` grows, and at t0 for the picture of the
    initialisation.
    """
    n = samples["estimator.images_processed"]
    new = np.flatnonzero(np.diff(n) > 0) + 1
    first = int(n[0] > 0 and samples["estimator.meas_reliable"][0] > 0.5)
    return int(np.sum(samples["estimator.meas_reliable"][new] > 0.5)) + first


def write_summary(out_dir: Path, title: str, rows: dict) -> None:
    """``summary.txt`` (aligned, human) and ``summary.json`` (machine) in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    width = max(len(k) for k in rows)
    lines = [title, "=" * len(title)] + [f"{k:<{width}}  {_fmt(v)}" for k, v in rows.items()]
    (out_dir / "summary.txt").write_text("\n".join(lines) + "\n")
    (out_dir / "summary.json").write_text(json.dumps(rows, indent=2, default=float) + "\n")
    print("\n".join(lines))


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@register("free_drift")
def free_drift_report(structure, result, out_dir: Path, observers=()) -> None:
    s = result.samples
    t, r = s["time"], vector(s, "dynamics.r_TC_H")
    plt = figure()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, axis in enumerate("XYZ"):
        ax1.plot(t, 100 * (r[:, i] - r[0, i]), label=f"{axis}_H")
    ax1.set_xlabel("time [s]"), ax1.set_ylabel("r_TC_H(t) - r_TC_H(0) [cm]"), ax1.legend(), ax1.grid(True)
    ax1.set_title("drift from the release point, Hill frame")
    ax2.plot(r[:, 1], r[:, 0]), ax2.plot(r[0, 1], r[0, 0], "go", label="release")
    ax2.set_xlabel("Y_H along-track [m]"), ax2.set_ylabel("X_H radial [m]"), ax2.grid(True), ax2.legend()
    ax2.set_title("path in the orbit plane")
    fig.tight_layout()
    fig.savefig(out_dir / "free_drift.png", dpi=110)
    plt.close(fig)
    write_summary(out_dir, "free drift", {
        "simulated [s]": float(t[-1]),
        "r_TC_H at start [m]": r[0].tolist(),
        "r_TC_H at end [m]": r[-1].tolist(),
        "drift |r(end) - r(0)| [m]": float(np.linalg.norm(r[-1] - r[0])),
        "wall time [s]": result.wall_time,
        "real-time factor": result.real_time_factor,
    })


def _grabber(structure):
    from rpo.systems.proximity_report import ImageGrabber

    step = structure.step_of(structure.component("camera"))
    last = (structure.stop_time or 0.0) - step  # the last picture is taken one camera step before the end
    return [ImageGrabber("camera", [min(t, last) for t in _fig14_times(structure)], step)]


def _fig14_times(structure):
    from rpo.systems.proximity_report import FIG14_TIMES

    if structure.name.startswith("motion_estimation"):
        stop = structure.stop_time or 100.0
        return tuple(np.linspace(0.0, stop, 6).round(0))
    return FIG14_TIMES


@register("proximity", observers=_grabber)
def proximity_report(structure, result, out_dir: Path, observers=()) -> None:
    from rpo.systems.proximity_report import proximity_report as write

    images = next((o.images for o in observers if hasattr(o, "images")), None)
    write(structure, result, out_dir, images)


def motion_estimation_report(structure, result, out_dir: Path, observers=()) -> None:
    from rpo.systems.motion_report import motion_report

    images = next((o.images for o in observers if hasattr(o, "images")), None)
    motion_report(structure, result, out_dir, images)


register("motion_estimation", observers=_grabber)(motion_estimation_report)
register("motion_estimation_long", observers=_grabber)(motion_estimation_report)
