"""Summary and the paper's figures (Fig. 11-14, and fig15 estimate vs truth) for the closed-loop manoeuvre.

Everything here is computed from the recorded results (truth from the
dynamics FMU, guidance reference and θ_LOS from the controller, estimates
from the estimator) plus, for Fig. 14, the left/right images grabbed during
the run (:class:`~rpo.systems.reports.images.ImageGrabber`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.blocks.frames import angles_between, dcm
from rpo.systems.reports.common import figure, reliable_count, save_figure, vector, write_summary
from rpo.systems.reports.estimate import estimate_vs_truth
from rpo.systems.reports.relative import SETTLE_S, chaser_in_T

__all__ = ["SETTLE_S", "chaser_in_T", "errors", "proximity_report"]


def errors(samples: np.ndarray) -> dict[str, np.ndarray]:
    """Time series of the errors the summary and the tests look at."""
    t = samples["time"]
    r_T = chaser_in_T(samples)
    ref = vector(samples, "controller.r_req_T")
    est_r = vector(samples, "estimator.r_CT_C_est")
    true_r = vector(samples, "dynamics.r_CT_C")
    q_est, q_true = vector(samples, "estimator.q_TC_est", 4), vector(samples, "dynamics.q_TC", 4)
    att = np.degrees(angles_between(q_est, q_true))
    return {"t": t, "r_T": r_T, "ref_T": ref, "pos_err_T": r_T - ref,
            "est_pos_err": np.linalg.norm(est_r - true_r, axis=1), "est_att_err_deg": att,
            "theta_LOS_deg": np.degrees(samples["controller.theta_LOS"])}


def proximity_report(structure, result, out_dir: Path, images: dict | None = None) -> dict:
    """Write summary.txt/.json, fig11..fig13 and fig15 (fig14 with images) PNGs; return the summary."""
    s = result.samples
    e = errors(s)
    settle = SETTLE_S if e["t"][-1] > 2 * SETTLE_S else 0.0  # a short run: judge all of it
    after = e["t"] >= settle
    err = e["pos_err_T"][after]
    n_img = int(s["estimator.images_processed"][-1])
    reliable = reliable_count(s)
    a = f"after {settle:.0f} s"  # the keys stay fixed; judged_after says from when
    est_pos, est_att = e["est_pos_err"][after], e["est_att_err_deg"][after]
    rows = {  # key -> (the label of summary.txt, value); units in SUMMARY_UNITS
        "simulated_time": ("simulated [s]", float(e["t"][-1])),
        "judged_after": ("errors judged after [s]", settle),
        "position_error_max_abs_T": (f"position error {a}, max |X_T|,|Y_T|,|Z_T| [m]",
                                     np.abs(err).max(axis=0).tolist()),
        "position_error_rms_T": (f"position error {a}, RMS X_T,Y_T,Z_T [m]",
                                 np.sqrt((err ** 2).mean(axis=0)).tolist()),
        "position_error_norm_max": (f"max |position error| {a} [m]", float(np.linalg.norm(err, axis=1).max())),
        "theta_los_max": ("theta_LOS max over the run [deg]", float(np.nanmax(e["theta_LOS_deg"]))),
        "theta_los_max_after": (f"theta_LOS max {a} [deg]", float(np.nanmax(e["theta_LOS_deg"][after]))),
        "est_position_error_median": (f"estimation error |r_CT_C| {a}, median [m]", float(np.nanmedian(est_pos))),
        "est_position_error_max": (f"estimation error |r_CT_C| {a}, max [m]", float(np.nanmax(est_pos))),
        "est_attitude_error_median": (f"estimation error attitude {a}, median [deg]", float(np.nanmedian(est_att))),
        "est_attitude_error_max": (f"estimation error attitude {a}, max [deg]", float(np.nanmax(est_att))),
        "images_processed": ("images processed", n_img),
        "measurements_reliable": ("measurements reliable", reliable),
        "measurements_unreliable": ("measurements unreliable", max(n_img - reliable, 0)),
        "wall_time": ("wall time [s]", result.wall_time),
        "real_time_factor": ("real-time factor", result.real_time_factor),
        "cpu_time_per_fmu": ("cpu time per FMU [s]", {k: round(v, 3) for k, v in result.cpu_time.items()}),
    }
    summary = write_summary(out_dir, "closed-loop proximity manoeuvre (paper section 3.3)", rows)["values"]
    _save(fig11_figure(e), out_dir / "fig11_path_T.png")
    _fig12(e, out_dir)
    _save(fig13_figure(s, structure), out_dir / "fig13_fov.png")
    estimate_vs_truth(s, out_dir / "fig15_estimate_vs_truth.png",
                      "Estimate vs truth during the manoeuvre: vision estimate minus the dynamics' truth")
    if images:
        from rpo.systems.reports.fig14 import fig14  # the estimator's stereo and ICP: only with images

        fig14(structure, s, images, out_dir / "fig14_images.png")
    return summary


def fig11_figure(e: dict):
    """Fig. 11: the 3-D path and the Y_T-Z_T side view, both at equal scale on every axis.

    Parameters
    ----------
    e : dict
        :func:`errors` of a run (``r_T``, ``ref_T`` (N, 3) in {T} [m]).

    Returns
    -------
    matplotlib.figure.Figure
        Axes: the 3-D path, the side view (with the deviation inset).
    """
    plt = figure()
    fig = plt.figure(figsize=(11, 5.2))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*e["r_T"].T, label="chaser (truth)")
    ax.plot(*e["ref_T"].T, "k--", lw=1, label="reference r_req_T")
    ax.scatter([0], [0], [0], c="r", marker="s", s=40, label="target centre")
    ax.set_xlabel("X_T [m]"), ax.set_ylabel("Y_T [m]"), ax.set_zlabel("Z_T [m]")
    # equal scale on a cube: a 0.2 m deviation looks like 0.2 m next to 18 m (Fig. 12 shows it enlarged)
    _cube_limits(ax, np.vstack([e["r_T"], e["ref_T"], np.zeros((1, 3))]))
    ax.set_aspect("equal")
    ax.set_title("3-D, equal scale", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    side = fig.add_subplot(1, 2, 2)
    side.plot(e["r_T"][:, 1], e["r_T"][:, 2], label="chaser (truth)")
    side.plot(e["ref_T"][:, 1], e["ref_T"][:, 2], "k--", lw=1, label="reference")
    side.plot(0, 0, "rs", label="target centre")
    side.set_aspect("equal", adjustable="datalim")
    side.set_xlabel("Y_T [m]"), side.set_ylabel("Z_T [m]"), side.grid(True)
    side.set_title("side view (Y_T, Z_T), equal scale; inset: deviation from the reference", fontsize=9)
    _deviation_inset(side, e)
    fig.suptitle("Fig. 11: position of the chaser in {T}", fontsize=11)
    fig.tight_layout()
    return fig


def _cube_limits(ax, points: np.ndarray) -> None:
    """The same span on the three axes of a 3-D plot, holding ``points``."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    half = 0.55 * float(np.max(hi - lo))  # 10 % margin
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), 0.5 * (lo + hi)):
        set_lim(c - half, c + half)


def _deviation_inset(ax, e) -> None:
    """Inset: the deviation from the reference in the Y_T-Z_T plane, in cm, equal scale."""
    d = 100.0 * (e["r_T"] - e["ref_T"])
    ins = ax.inset_axes((0.08, 0.45, 0.42, 0.42))
    ins.plot(d[:, 1], d[:, 2], lw=0.8)
    ins.plot(0, 0, "k+", ms=8)
    ins.set_aspect("equal", adjustable="datalim")
    ins.set_xlabel("dY_T [cm]", fontsize=7, labelpad=1), ins.set_ylabel("dZ_T [cm]", fontsize=7, labelpad=1)
    ins.tick_params(labelsize=6)
    ins.grid(True, lw=0.4)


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


def fig13_figure(s: np.ndarray, structure):
    """Fig. 13: the target in the left image over the run, centre track and outlines, whole FOV.

    Parameters
    ----------
    s : structured ndarray
        Recorded results with ``dynamics.r_CT_C`` and ``dynamics.q_TC``.
    structure : SystemStructure
        The system run: the camera's ``width``, ``height``, ``hfov_deg``,
        ``baseline`` and target mesh.

    Returns
    -------
    matplotlib.figure.Figure
        First axes: the image plane, ``u`` 0..width and ``v`` height..0 [px].
    """
    from rpo.blocks.scene.rig import StereoRig

    rig = StereoRig(**_rig_params(structure))
    t, r_CT_C, q_TC = s["time"], vector(s, "dynamics.r_CT_C"), vector(s, "dynamics.q_TC", 4)
    uv = rig.project(r_CT_C)[0]
    plt = figure()
    fig, ax = plt.subplots(figsize=(8, 5.6))
    ax.add_patch(plt.Rectangle((0, 0), rig.width, rig.height, fill=False, color="k", lw=2, label="FOV border"))
    cmap, norm = plt.get_cmap("viridis"), plt.Normalize(t[0], t[-1])
    vertices = _target_vertices(structure)
    for i in _outline_samples(t):
        hull = _outline(rig, vertices, r_CT_C[i], q_TC[i])
        if hull is not None:
            ax.fill(*hull.T, fc=cmap(norm(t[i])), ec=cmap(norm(t[i])), alpha=0.25, lw=1.2)
    sc = ax.scatter(uv[:, 0], uv[:, 1], c=t, s=3, cmap=cmap, norm=norm, label="target centre")
    fig.colorbar(sc, ax=ax, label="time [s]")
    ax.set_xlim(0, rig.width), ax.set_ylim(rig.height, 0)  # image rows grow downward
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]"), ax.set_ylabel("v [px]")
    off = np.nanmax(np.hypot(uv[:, 0] - rig.cx, uv[:, 1] - rig.cy))
    ax.set_title(f"Fig. 13: the target in the left camera's {rig.width}x{rig.height} px image "
                 f"(outlines at {len(_outline_samples(t))} times)\ncentre at most {off:.1f} px from the "
                 f"image centre; inset: centre track enlarged", fontsize=9)
    _centre_inset(ax, uv, t, cmap, norm, rig)
    ax.legend(loc="lower left", fontsize=8)
    return fig


def _centre_inset(ax, uv, t, cmap, norm, rig) -> None:
    """Inset in the top-right corner: the centre track with its own pixel scale."""
    ins = ax.inset_axes((0.70, 0.62, 0.28, 0.35))
    ins.scatter(uv[:, 0], uv[:, 1], c=t, s=2, cmap=cmap, norm=norm)
    ins.plot(rig.cx, rig.cy, "k+", ms=8)
    ins.set_aspect("equal", adjustable="datalim")
    ins.invert_yaxis()
    ins.set_title("centre track (+: image centre)", fontsize=7, pad=2)
    ins.set_xlabel("u [px]", fontsize=7, labelpad=1), ins.set_ylabel("v [px]", fontsize=7, labelpad=1)
    ins.tick_params(labelsize=6)
    ins.grid(True, lw=0.4)


def _target_vertices(structure) -> np.ndarray:
    """The camera's target mesh vertices in {T} [m]."""
    from rpo.blocks.scene.target import target_from_spec

    cam = structure.component("camera").params
    return target_from_spec(str(cam.get("target", "")), float(cam.get("target_scale", 1.0))).vertices


def _outline_samples(t: np.ndarray, n: int = 6) -> np.ndarray:
    """Indices of ``n`` samples evenly spread over the run."""
    return np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], n)).clip(0, len(t) - 1))


def _outline(rig, vertices_T: np.ndarray, r_CT_C: np.ndarray, q_TC: np.ndarray) -> np.ndarray | None:
    """Convex outline [px] of the target in the left image (None when behind the camera)."""
    from scipy.spatial import ConvexHull

    points_C = r_CT_C + vertices_T @ dcm(q_TC)  # p_C = r_CT_C + D_CT X_T, D_CT = D_TC^T
    uv = rig.project(points_C)[0]
    uv = uv[np.isfinite(uv).all(axis=1)]
    if len(uv) < 3:
        return None
    return uv[ConvexHull(uv).vertices]


def _save(fig, path: Path) -> None:
    save_figure(fig, path, dpi=110)
    figure().close(fig)


def _rig_params(structure) -> dict:
    cam = structure.component("camera").params
    return {k: cam[k] for k in ("width", "height", "hfov_deg", "baseline") if k in cam}
