"""Summary and figures of scenario C: following a nutating target (issue 14).

From the recorded run and a truth-feedback rerun of the same manoeuvre
(:func:`~rpo.systems.reports.twin.truth_twin`, plain blocks in this process):

* ``nutating_path.png``: the chaser's path and the reference in {T} (a hold
  point is a point there) and in {H} (the synchronised hold sweeps a cone);
* ``nutating_errors.png``: the error per axis in {T}, θ_LOS, the cumulative
  Δv of vision and truth feedback, the rate estimation error;
* ``fig14_images.png``: left images with measured and matched model points.

Errors are judged once the synchronisation has settled (the end of the
blend into it plus the loop's 60 s transient); the rate estimate once the
attitude filter has converged (100 s: five images, cf. Fig. 8).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.blocks.frames import dcm
from rpo.systems.reports.common import figure, reliable_count, save_figure, vector, write_summary
from rpo.systems.reports.images import ImageGrabber
from rpo.systems.reports.relative import SETTLE_S, chaser_in_T
from rpo.systems.reports.truth_loop import AXES_T, truth_loop_series
from rpo.systems.reports.twin import truth_twin

RATE_CONVERGED_S = 100.0
IMAGE_TIMES = (5.0, 150.0, 300.0, 550.0, 895.0)  # start, crossing, synchronised at 18 m, moving in, 8 m


def image_observers(structure) -> list[ImageGrabber]:
    """Observer factory: the camera images of :data:`IMAGE_TIMES` (clipped to the run)."""
    step = structure.step_of(structure.component("camera"))
    last = (structure.stop_time or 0.0) - step
    return [ImageGrabber("camera", sorted({min(t, last) for t in IMAGE_TIMES}), step)]


def settle_time(structure) -> float:
    """When the errors are judged [s]: the end of the blend into synchronisation + 60 s."""
    p = structure.component("controller").params
    return float(p.get("sync_t[2]", 0.0)) + SETTLE_S


def reference_in_H(s: np.ndarray) -> np.ndarray:
    """The guidance reference ``r_req_T`` turned into {H} with the true attitudes, (N, 3) [m]."""
    D_HT = [dcm(qh) @ dcm(qt).T for qh, qt in zip(vector(s, "dynamics.q_HI", 4), vector(s, "dynamics.q_TI", 4))]
    return np.einsum("nij,nj->ni", np.array(D_HT), vector(s, "controller.r_req_T"))


def series(structure, s: np.ndarray) -> dict[str, np.ndarray]:
    """Errors, θ_LOS, Δv, paths and the rate error of a recorded vision run.

    Parameters
    ----------
    structure : SystemStructure
        The system run (its controller's ``m_C`` for Δv).
    s : structured ndarray
        Recorded results: the dynamics' truth, the controller's reference and
        diagnostics, the estimator's rate.

    Returns
    -------
    dict
        :func:`~rpo.systems.reports.truth_loop.truth_loop_series` plus
        ``r_T``, ``ref_T``, ``r_H``, ``ref_H`` (N, 3) [m], ``rate_err_deg``
        (N,) [deg/s] and ``sync`` (N,), the synchronisation fraction.
    """
    e = truth_loop_series(structure, s)
    w_err = vector(s, "estimator.omega_IT_T_est") - vector(s, "dynamics.omega_IT_T")
    e.update(r_T=chaser_in_T(s), ref_T=vector(s, "controller.r_req_T"), r_H=vector(s, "dynamics.r_TC_H"),
             ref_H=reference_in_H(s), rate_err_deg=np.degrees(np.linalg.norm(w_err, axis=1)),
             sync=s["controller.sync_fraction"])
    return e


def nutating_report(structure, result, out_dir: Path, images: dict | None = None) -> dict:
    """Write summary.txt/.json and the scenario C figures; return the summary.

    Parameters
    ----------
    structure : SystemStructure
        The system run (``nutating_follow`` or a shortened copy).
    result : RunResult
        Its recorded results (every output).
    out_dir : Path
        Output folder.
    images : dict, optional
        Grabbed camera images by time, for ``fig14_images.png``.

    Returns
    -------
    dict
        The summary values.
    """
    s = result.samples
    e = series(structure, s)
    twin = truth_twin(structure, float(e["t"][-1]))
    tw = truth_loop_series(structure, twin.samples)
    settle = settle_time(structure)
    after, tw_after = e["t"] >= settle, tw["t"] >= settle
    conv = e["t"] >= RATE_CONVERGED_S
    err = e["err_T"][after] if after.any() else np.full((1, 3), np.nan)
    tw_err = tw["err_T"][tw_after] if tw_after.any() else np.full((1, 3), np.nan)
    n_img = int(s["estimator.images_processed"][-1])
    rows = {
        "simulated_time": ("simulated [s]", float(e["t"][-1])),
        "judged_after": ("errors judged after [s]", settle),
        "position_error_max_abs_T": ("vision: position error in {T} after settling, max |X|,|Y|,|Z| [m]",
                                     np.abs(err).max(axis=0).tolist()),
        "position_error_rms_T": ("vision: position error in {T} after settling, RMS X,Y,Z [m]",
                                 np.sqrt((err ** 2).mean(axis=0)).tolist()),
        "theta_LOS max after settling [deg]": _stat(np.nanmax, e["theta_LOS_deg"][after]),
        "tracking_error_max_abs_T": ("truth feedback: error in {T} after settling, max |X|,|Y|,|Z| [m]",
                                     np.abs(tw_err).max(axis=0).tolist()),
        "truth theta_LOS max after settling [deg]": _stat(np.nanmax, tw["theta_LOS_deg"][tw_after]),
        "delta_v": ("vision: delta-v of the thrusters [m/s]", float(e["dv"][-1])),
        "truth delta-v [m/s]": float(tw["dv"][-1]),
        "delta-v vision / truth [1]": float(e["dv"][-1] / tw["dv"][-1]) if tw["dv"][-1] > 0 else float("nan"),
        "rate estimation error after convergence, max [deg/s]": _stat(np.max, e["rate_err_deg"][conv]),
        "rate estimation error after convergence, median [deg/s]": _stat(np.median, e["rate_err_deg"][conv]),
        "sync infeasible samples [1]": int(np.sum(s["controller.sync_feasible"] < 0.5)),
        "images_processed": ("images processed", n_img),
        "measurements_reliable": ("measurements reliable", reliable_count(s)),
        "wall_time": ("wall time [s]", result.wall_time),
        "real_time_factor": ("real-time factor", result.real_time_factor),
    }
    summary = write_summary(out_dir, "scenario C: following a nutating target (issue 14)", rows)["values"]
    _paths(e, out_dir / "nutating_path.png")
    _errors(e, tw, settle, out_dir / "nutating_errors.png")
    if images:
        from rpo.systems.reports.fig14 import fig14  # the estimator's stereo and ICP: only with images

        fig14(structure, s, images, out_dir / "fig14_images.png",
              "Scenario C: left images, measured points (blue) and matched model points (red)")
    return summary


def _stat(f, x: np.ndarray) -> float:
    """``f(x)`` as a float, NaN for an empty ``x`` (a run shorter than the settling)."""
    return float(f(x)) if x.size else float("nan")


def _paths(e, path: Path) -> None:
    plt = figure()
    fig = plt.figure(figsize=(11, 5.2))
    for k, (frame, chaser, ref) in enumerate((("T", e["r_T"], e["ref_T"]), ("H", e["r_H"], e["ref_H"]))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.plot(*ref.T, "k--", lw=0.8, label="reference")
        ax.plot(*chaser.T, "C0", lw=1.2, label="chaser (truth)")
        ax.scatter(*chaser[0], c="g", s=20, label="start")
        ax.scatter(*chaser[-1], c="r", s=20, label="end")
        ax.scatter(0, 0, 0, c="k", marker="*", s=60, label="target c.o.m.")
        ax.set_xlabel(f"X_{frame} [m]"), ax.set_ylabel(f"Y_{frame} [m]"), ax.set_zlabel(f"Z_{frame} [m]")
        lim = np.abs(np.vstack([chaser, ref])).max()
        ax.set_xlim(-lim / 2, lim / 2), ax.set_ylim(0, lim), ax.set_zlim(-lim / 2, lim / 2)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title({"T": "in {T}: hold points are points", "H": "in {H}: the synchronised hold cones"}[frame],
                     fontsize=9)
    fig.axes[0].legend(loc="upper left", fontsize=7)
    fig.suptitle("Scenario C: chaser path around the nutating target", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def _errors(e, tw, settle: float, path: Path) -> None:
    plt = figure()
    fig, (ax_e, ax_los, ax_dv, ax_w) = plt.subplots(4, 1, figsize=(8.5, 10), sharex=True)
    for i, name in enumerate(AXES_T):
        ax_e.plot(e["t"], e["err_T"][:, i], lw=1, color=f"C{i}", label=f"{name} vision")
        ax_e.plot(tw["t"], tw["err_T"][:, i], lw=0.8, ls="--", color=f"C{i}", label=f"{name} truth")
    ax_e.axhspan(-0.5, 0.5, color="0.9", zorder=0)
    lim = max(0.6, 1.1 * float(np.nanmax(np.abs(e["err_T"][e["t"] >= 10.0]), initial=0.0)))
    ax_e.set_ylim(-lim, lim)
    ax_e.set_ylabel("chaser - reference [m]")
    ax_e.set_title("error per axis in {T} (grey: the 0.5 m target after settling)", fontsize=9)
    ax_e.legend(loc="upper right", fontsize=7, ncol=3)
    ax_los.plot(e["t"], e["theta_LOS_deg"], "C4", lw=1, label="vision")
    ax_los.plot(tw["t"], tw["theta_LOS_deg"], "k--", lw=0.8, label="truth")
    ax_los.axhline(1.0, c="k", ls=":", lw=1)  # the 1 deg
    ax_los.set_ylim(0, max(1.2, 1.1 * float(np.nanmax(e["theta_LOS_deg"][e["t"] >= 10.0], initial=0.0))))
    ax_los.set_ylabel("θ_LOS [deg]"), ax_los.legend(fontsize=7)
    ax_dv.plot(e["t"], e["dv"], "C0", label=f"vision {e['dv'][-1]:.2f} m/s")
    ax_dv.plot(tw["t"], tw["dv"], "k--", label=f"truth {tw['dv'][-1]:.2f} m/s")
    ax_dv2 = ax_dv.twinx()
    ax_dv2.plot(e["t"], e["sync"], "0.6", lw=0.8)
    ax_dv2.set_ylabel("sync fraction s", color="0.5"), ax_dv2.set_ylim(-0.05, 1.05)
    ax_dv.set_ylabel("cumulative Δv [m/s]"), ax_dv.legend(loc="upper left", fontsize=7)
    ax_w.semilogy(e["t"], np.maximum(e["rate_err_deg"], 1e-4), "C3", lw=1)
    ax_w.axhline(0.05, c="k", ls=":", lw=1)
    ax_w.set_ylabel("|ω est - true| [deg/s]"), ax_w.set_xlabel("time [s]")
    for ax in (ax_e, ax_los, ax_dv, ax_w):
        ax.grid(True)
        ax.axvline(settle, c="0.5", ls=":", lw=1)
    fig.suptitle("Scenario C: vision in the loop vs truth feedback of the same manoeuvre", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
