"""Summary and figures of Scenario A, motion estimation of a tumbling target (§2.6).

Fig. 8 of the paper: estimated vs true relative quaternion; Fig. 7: measured
points and matched model points over the images. Errors are reported after
the filter's convergence (``CONVERGED_S``: the first reliable images fix the
attitude rate, as in the paper where the first two reliable measurements did).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.blocks.frames import angles_between, canonical
from rpo.systems.reports.common import (error_rows, figure, image_rows, save_figure, timing_rows, vector,
                                        write_summary)
from rpo.systems.reports.estimate import error_panels
from rpo.systems.reports.envelope import envelope_rows

CONVERGED_S = 20.0


def motion_errors(s: np.ndarray) -> dict[str, np.ndarray]:
    """Estimated vs true attitude and position over a run.

    Parameters
    ----------
    s : structured ndarray
        Recorded results with the estimator's and the dynamics' poses.

    Returns
    -------
    dict
        ``t`` [s], ``att_deg`` (angle between estimated and true ``q_TC``
        [deg]), ``pos_m`` (``|r_CT_C_est - r_CT_C|`` [m]) and the series.
    """
    t = s["time"]
    q_est, q_true = vector(s, "estimator.q_TC_est", 4), vector(s, "dynamics.q_TC", 4)
    r_est, r_true = vector(s, "estimator.r_CT_C_est"), vector(s, "dynamics.r_CT_C")
    att = np.degrees(angles_between(q_est, q_true))
    return {"t": t, "att_deg": att, "pos_m": np.linalg.norm(r_est - r_true, axis=1),
            "q_est": q_est, "q_true": q_true, "r_est": r_est, "r_true": r_true}


def motion_report(structure, result, out_dir: Path, images: dict | None = None) -> dict:
    """Write summary.txt/.json, Fig. 8 and (with images) Fig. 7 into ``out_dir``.

    Parameters
    ----------
    structure : SystemStructure
        The system run: its estimator's prior sets the envelope conditions.
    result : RunResult
        The run: ``samples`` with the estimator's and the dynamics' poses,
        ``wall_time``, ``real_time_factor`` and ``cpu_time``.
    out_dir : Path
        Where the summary and the figures go.
    images : dict, optional
        Start time [s] -> (left, right) image strings grabbed during the run.

    Returns
    -------
    dict
        The summary rows.
    """
    s = result.samples
    e = motion_errors(s)
    converged = CONVERGED_S if e["t"][-1] > 2 * CONVERGED_S else 0.0  # a short run: judge all of it
    after = (e["t"] >= converged) & (s["estimator.est_valid"] > 0.5)
    a = f"after {converged:.0f} s"  # the keys stay fixed; judged_after says from when
    rows = {  # key -> (the label of summary.txt, value); units in SUMMARY_UNITS
        "simulated_time": ("simulated [s]", float(e["t"][-1])),
        "judged_after": ("errors judged after [s]", converged),
        **error_rows("attitude", "deg", e["att_deg"][after], a),
        **error_rows("position", "m", e["pos_m"][after], a),
        **image_rows(s),
        **timing_rows(result),
    }
    rows.update(envelope_rows(structure, s, e["att_deg"], e["pos_m"], getattr(result, "cpu_time", None)))  # issue 11
    summary = write_summary(out_dir, f"motion estimation of a tumbling target ({structure.name})", rows)["values"]
    fig = fig8_figure(e, s)
    save_figure(fig, out_dir / "fig8_quaternion.png", dpi=110)
    figure().close(fig)
    if images:
        from rpo.systems.reports.fig14 import fig14  # the estimator's stereo and ICP: only with images

        fig14(structure, s, images, out_dir / "fig7_icp_matches.png",
              title="Fig. 7: ICP on the image series, measured points (blue) and model points after ICP (red)")
    return summary


def fig8_figure(e: dict, s: np.ndarray):
    """Fig. 8: estimated vs true q_TC, then the attitude error [deg] and the position error [m].

    Parameters
    ----------
    e : dict
        :func:`motion_errors` of the run.
    s : structured ndarray
        The recorded results (measurement marks).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes sharing time: quaternion, attitude error, position error.
    """
    plt = figure()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True, height_ratios=(1.4, 1, 1))
    # same sign for the plot: estimates and truth are both canonical (w >= 0)
    q_est = np.array([canonical(q) for q in e["q_est"]])
    for i, (name, c) in enumerate(zip(("x", "y", "z", "w"), ("C0", "C1", "C2", "C3"))):
        axes[0].plot(e["t"], e["q_true"][:, i], c=c, label=f"q_TC {name} true")
        axes[0].plot(e["t"], q_est[:, i], "--", c=c, label=f"{name} estimated")
    axes[0].set_ylabel("q_TC [-]"), axes[0].grid(True), axes[0].legend(ncol=4, fontsize=7)
    axes[0].set_title("Fig. 8: estimated vs true relative attitude, and the estimation errors")
    # position and attitude errors on their own axes and units (no scaled curve sharing an axis)
    error_panels(axes[2], axes[1], s, per_axis=False)
    axes[2].set_xlabel("time [s]")
    fig.tight_layout()
    return fig
