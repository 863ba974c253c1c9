"""Summary and figure of the free drift (dynamics alone, no control)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.systems.reports.common import figure, save_figure, vector, write_summary


def free_drift_report(structure, result, out_dir: Path, observers=()) -> None:
    """Write ``summary.txt``/``.json`` and ``free_drift.png`` into ``out_dir``.

    Parameters
    ----------
    structure : SystemStructure
        The system run (unused: the report reads only the results).
    result : RunResult
        Its results, with ``dynamics.r_TC_H[1..3]`` recorded.
    out_dir : Path
        Output folder.
    observers : sequence, optional
        The run's observers (unused).
    """
    s = result.samples
    t, r = s["time"], vector(s, "dynamics.r_TC_H")
    out_dir.mkdir(parents=True, exist_ok=True)  # the figure is written before the summary
    plt = figure()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for i, axis in enumerate("XYZ"):
        ax1.plot(t, 100 * (r[:, i] - r[0, i]), label=f"{axis}_H")
    ax1.set_xlabel("time [s]"), ax1.set_ylabel("r_TC_H(t) - r_TC_H(0) [cm]"), ax1.legend(), ax1.grid(True)
    ax1.set_title("drift from the release point, Hill frame")
    d = 100 * (r - r[0])
    ax2.plot(d[:, 1], d[:, 0]), ax2.plot(0, 0, "go", label=f"release at Y_H = {r[0, 1]:g} m")
    # equal scale: the radial drift is a fifth of the along-track one, and looks it
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_xlabel("Y_H - Y_H(0), along-track [cm]"), ax2.set_ylabel("X_H - X_H(0), radial [cm]")
    ax2.grid(True), ax2.legend()
    ax2.set_title("path in the orbit plane from the release point, equal scale")
    fig.tight_layout()
    save_figure(fig, out_dir / "free_drift.png", dpi=110)
    plt.close(fig)
    write_summary(out_dir, "free drift", {
        "simulated_time": ("simulated [s]", float(t[-1])),
        "r_TC_H_start": ("r_TC_H at start [m]", r[0].tolist()),
        "r_TC_H_end": ("r_TC_H at end [m]", r[-1].tolist()),
        "drift": ("drift |r(end) - r(0)| [m]", float(np.linalg.norm(r[-1] - r[0]))),
        "wall_time": ("wall time [s]", result.wall_time),
        "real_time_factor": ("real-time factor", result.real_time_factor),
    })
