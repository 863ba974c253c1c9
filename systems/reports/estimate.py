"""Vision estimate against the truth: error panels with the measurement marks.

Shared by the manoeuvre's estimate-vs-truth figure (``fig15_estimate_vs_truth.png``)
and Fig. 8 of the motion estimation. Each processed image is marked where the
estimator's ``images_processed`` count grows: a green tick when the
measurement was classified reliable, a red cross when not; spans without a
valid estimate (``est_valid`` false) are shaded grey.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.blocks.frames import angles_between
from rpo.systems.reports.common import figure, save_figure, vector

AXES_C = ("X_C", "Y_C", "Z_C")


def estimation_errors(s: np.ndarray) -> dict[str, np.ndarray]:
    """Estimate minus truth over a run, from the recorded results.

    Parameters
    ----------
    s : structured ndarray
        Recorded results with ``estimator.r_CT_C_est``, ``estimator.q_TC_est``,
        ``dynamics.r_CT_C`` and ``dynamics.q_TC``.

    Returns
    -------
    dict
        ``t`` (N,) [s]; ``pos_C`` (N, 3), ``r_CT_C_est - r_CT_C`` in {C} [m];
        ``pos`` (N,), its norm [m]; ``att_deg`` (N,), angle between the
        estimated and true ``q_TC`` [deg], NaN where no estimate exists yet
        (a quaternion of norm < 0.5).
    """
    pos_C = vector(s, "estimator.r_CT_C_est") - vector(s, "dynamics.r_CT_C")
    q_est, q_true = vector(s, "estimator.q_TC_est", 4), vector(s, "dynamics.q_TC", 4)
    att = np.degrees(angles_between(q_est, q_true))
    return {"t": s["time"], "pos_C": pos_C, "pos": np.linalg.norm(pos_C, axis=1), "att_deg": att}


def measurement_times(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] of the processed images, split into reliable and unreliable.

    Parameters
    ----------
    s : structured ndarray
        Recorded results with ``estimator.images_processed`` and
        ``estimator.meas_reliable`` (the class of the last processed image).

    Returns
    -------
    reliable, unreliable : ndarray
        Sample times at which a new image's measurement appeared.
    """
    n = s["estimator.images_processed"]
    new = np.flatnonzero(np.diff(n) > 0) + 1
    if n[0] > 0:  # the picture of the initialisation
        new = np.concatenate([[0], new])
    ok = s["estimator.meas_reliable"][new] > 0.5
    return s["time"][new[ok]], s["time"][new[~ok]]


def mark_measurements(ax, s: np.ndarray, legend: bool = False) -> None:
    """Mark processed images on a time axis and shade the spans without a valid estimate.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        An axis with time [s] along x.
    s : structured ndarray
        Recorded results (see :func:`measurement_times`).
    legend : bool
        Label the marks for the axis legend.
    """
    good, bad = measurement_times(s)
    tr = ax.get_xaxis_transform()  # x in data, y in axes fraction: ticks along the bottom edge
    # a legend entry only for what is there: no "unreliable" key on a run without one
    ax.plot(good, np.full(good.size, 0.03), "|", c="tab:green", ms=9, mew=1.5, transform=tr,
            label=f"reliable measurement ({good.size})" if legend and good.size else None)
    ax.plot(bad, np.full(bad.size, 0.03), "x", c="tab:red", ms=6, mew=1.5, transform=tr,
            label=f"unreliable measurement ({bad.size})" if legend and bad.size else None)
    invalid = s["estimator.est_valid"] < 0.5
    if invalid.any():
        ax.fill_between(s["time"], 0, 1, where=invalid, color="0.85", transform=tr, step="post",
                        label="no valid estimate" if legend else None)


def error_panels(ax_pos, ax_att, s: np.ndarray, per_axis: bool = True) -> None:
    """Position error [m] and attitude error [deg] vs time, each on its own axis.

    Parameters
    ----------
    ax_pos, ax_att : matplotlib.axes.Axes
        Axes for the position and the attitude error.
    s : structured ndarray
        Recorded results (see :func:`estimation_errors`).
    per_axis : bool
        Also draw the {C} components of the position error, not only its norm.
    """
    e = estimation_errors(s)
    if per_axis:
        for i, name in enumerate(AXES_C):
            ax_pos.plot(e["t"], e["pos_C"][:, i], lw=0.9, label=f"{name} est - true")
    ax_pos.plot(e["t"], e["pos"], "k", lw=1.2, label="|r_CT_C est - true|")
    ax_pos.set_ylabel("position error [m]")
    if not per_axis:
        ax_pos.set_ylim(bottom=0)
    ax_att.plot(e["t"], e["att_deg"], "C4", lw=1.2, label="attitude error (q_TC)")
    ax_att.set_ylabel("attitude error [deg]")
    ax_att.set_ylim(bottom=0)
    mark_measurements(ax_pos, s, legend=True)
    mark_measurements(ax_att, s)
    for ax in (ax_pos, ax_att):
        ax.grid(True)
    # legends above the axes: inside they hide the error curves they explain
    for ax in (ax_pos, ax_att):
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), fontsize=7, ncol=4, frameon=False)


def estimate_vs_truth(s: np.ndarray, path: Path, title: str) -> None:
    """Write the two-panel estimate-vs-truth figure.

    Parameters
    ----------
    s : structured ndarray
        Recorded results of a run with the estimator.
    path : Path
        The PNG file.
    title : str
        Figure title.
    """
    plt = figure()
    fig, (ax_pos, ax_att) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    error_panels(ax_pos, ax_att, s)
    fig.suptitle(title, fontsize=10)
    ax_att.set_xlabel("time [s]")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
