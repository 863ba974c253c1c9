"""Summary and the paper's figures (Fig. 11-14) for the closed-loop manoeuvre.

Everything here is computed from the recorded results (truth from the
dynamics FMU, guidance reference and θ_LOS from the controller, estimates
from the estimator) plus, for Fig. 14, the left/right images grabbed during
the run (:class:`~rpo.systems.reports.images.ImageGrabber`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.blocks.frames import angle_between, dcm
from rpo.systems.reports.common import figure, reliable_count, save_figure, vector, write_summary
from rpo.systems.reports.images import grabbed_images

SETTLE_S = 60.0  # the paper's transient; the error bounds apply after it


def chaser_in_T(samples: np.ndarray, prefix: str = "dynamics") -> np.ndarray:
    """True chaser position relative to the target in {T}: r_TC_T = -D_TC r_CT_C."""
    r_CT_C = vector(samples, f"{prefix}.r_CT_C")
    q_TC = vector(samples, f"{prefix}.q_TC", 4)
    return np.array([-dcm(q) @ r for q, r in zip(q_TC, r_CT_C)])


def errors(samples: np.ndarray) -> dict[str, np.ndarray]:
    """Time series of the errors the summary and the tests look at."""
    t = samples["time"]
    r_T = chaser_in_T(samples)
    ref = vector(samples, "controller.r_req_T")
    est_r = vector(samples, "estimator.r_CT_C_est")
    true_r = vector(samples, "dynamics.r_CT_C")
    q_est, q_true = vector(samples, "estimator.q_TC_est", 4), vector(samples, "dynamics.q_TC", 4)
    att = np.array([np.degrees(angle_between(a, b)) if np.linalg.norm(a) > 0.5 else np.nan
                    for a, b in zip(q_est, q_true)])
    return {"t": t, "r_T": r_T, "ref_T": ref, "pos_err_T": r_T - ref,
            "est_pos_err": np.linalg.norm(est_r - true_r, axis=1), "est_att_err_deg": att,
            "theta_LOS_deg": np.degrees(samples["controller.theta_LOS"])}


def proximity_report(structure, result, out_dir: Path, images: dict | None = None) -> dict:
    """Write summary.txt/.json and fig11..fig14 PNGs into ``out_dir``; return the summary."""
    s = result.samples
    e = errors(s)
    settle = SETTLE_S if e["t"][-1] > 2 * SETTLE_S else 0.0  # a short run: judge all of it
    after = e["t"] >= settle
    err = e["pos_err_T"][after]
    n_img = int(s["estimator.images_processed"][-1])
    reliable = reliable_count(s)
    summary = {
        "simulated [s]": float(e["t"][-1]),
        f"position error after {settle:.0f} s, max |X_T|,|Y_T|,|Z_T| [m]": np.abs(err).max(axis=0).tolist(),
        f"position error after {settle:.0f} s, RMS X_T,Y_T,Z_T [m]": np.sqrt((err ** 2).mean(axis=0)).tolist(),
        f"max |position error| after {settle:.0f} s [m]": float(np.linalg.norm(err, axis=1).max()),
        "theta_LOS max over the run [deg]": float(np.nanmax(e["theta_LOS_deg"])),
        f"theta_LOS max after {settle:.0f} s [deg]": float(np.nanmax(e["theta_LOS_deg"][after])),
        f"estimation error |r_CT_C| after {settle:.0f} s, median / max [m]":
            [float(np.nanmedian(e["est_pos_err"][after])), float(np.nanmax(e["est_pos_err"][after]))],
        f"estimation error attitude after {settle:.0f} s, median / max [deg]":
            [float(np.nanmedian(e["est_att_err_deg"][after])), float(np.nanmax(e["est_att_err_deg"][after]))],
        "images processed": n_img,
        "measurements reliable / unreliable": [reliable, max(n_img - reliable, 0)],
        "wall time [s]": result.wall_time,
        "real-time factor": result.real_time_factor,
        "cpu time per FMU [s]": {k: round(v, 3) for k, v in result.cpu_time.items()},
    }
    write_summary(out_dir, "closed-loop proximity manoeuvre (paper section 3.3)", summary)
    _fig11(e, out_dir)
    _fig12(e, out_dir)
    _fig13(s, structure, out_dir)
    if images:
        from rpo.systems.reports.fig14 import fig14  # the estimator's stereo and ICP: only with images

        fig14(structure, s, images, out_dir / "fig14_images.png")
    return summary


def proximity_system_report(structure, result, out_dir: Path, observers=()) -> None:
    """The registered writer: :func:`proximity_report` with the images the observers kept.

    Parameters
    ----------
    structure : SystemStructure
        The system run.
    result : RunResult
        Its recorded results.
    out_dir : Path
        Output folder.
    observers : sequence, optional
        The run's observers; the first with ``images`` gives Fig. 14.
    """
    proximity_report(structure, result, out_dir, grabbed_images(observers))


def _fig11(e, out_dir: Path) -> None:
    plt = figure()
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*e["r_T"].T, label="chaser (truth)")
    ax.plot(*e["ref_T"].T, "k--", label="reference r_req_T")
    ax.scatter([0], [0], [0], c="r", marker="s", s=40, label="target centre")
    ax.set_xlabel("X_T [m]"), ax.set_ylabel("Y_T [m]"), ax.set_zlabel("Z_T [m]")
    ax.set_title("Fig. 11: 3-D position of the chaser in {T}")
    ax.legend(loc="upper left")
    save_figure(fig, out_dir / "fig11_path_T.png", dpi=110)
    plt.close(fig)


def _fig12(e, out_dir: Path) -> None:
    plt = figure()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("X_T", "Y_T", "Z_T"))):
        ax.plot(e["t"], e["r_T"][:, i], label="chaser (truth)")
        ax.plot(e["t"], e["ref_T"][:, i], "k--", label="reference")
        ax.set_ylabel(f"{name} [m]"), ax.grid(True)
    axes[0].legend(loc="best"), axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 12: chaser position in {T} with the reference")
    fig.tight_layout()
    save_figure(fig, out_dir / "fig12_xyz_T.png", dpi=110)
    plt.close(fig)


def _fig13(s, structure, out_dir: Path) -> None:
    from rpo.blocks.scene.rig import StereoRig

    rig = StereoRig(**_rig_params(structure))
    uv, _, depth = rig.project(vector(s, "dynamics.r_CT_C"))
    plt = figure()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.add_patch(plt.Rectangle((0, 0), rig.width, rig.height, fill=False, color="k"))
    sc = ax.scatter(uv[:, 0], uv[:, 1], c=s["time"], s=4, cmap="viridis")
    fig.colorbar(sc, label="time [s]")
    ax.set_xlim(-20, rig.width + 20), ax.set_ylim(rig.height + 20, -20)
    ax.set_xlabel("u [px]"), ax.set_ylabel("v [px]"), ax.set_aspect("equal")
    ax.set_title("Fig. 13: target centre in the left camera's FOV")
    save_figure(fig, out_dir / "fig13_fov.png", dpi=110)
    plt.close(fig)


def _rig_params(structure) -> dict:
    cam = structure.component("camera").params
    return {k: cam[k] for k in ("width", "height", "hfov_deg", "baseline") if k in cam}
