"""Fig. 14 / Fig. 7: left images with measured points and matched model points.

The images grabbed during the run are processed again here with the very
estimator configuration of the system (same stereo, front-surface and ICP
settings, built by the estimator block from the system's parameters),
pre-aligned at the pose the estimator had at that time. The measured stereo
points and the front-surface model points moved by the ICP result are
projected into the left image: when they lie on top of each other, the match
is good (the paper's blue on red).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.registration import register
from rpo.blocks.estimator.image_quality import ImageQualityError
from rpo.blocks.estimator.stereo import stereo_points
from rpo.blocks.frames import dcm
from rpo.systems.reports.common import block_params, figure, save_figure, vector


def overlay_points(block: VisionEstimatorBlock, left: str, right: str, q_TC0: np.ndarray,
                   r_CT_C0: np.ndarray) -> dict:
    """Measured and matched model points of one pair, as left-image pixels."""
    pipe, rig = block.pipeline, block.rig
    img_l, img_r = pipe.decode(left, right)
    surf = pipe.front.visible(q_TC0, r_CT_C0, rig, pipe.n_model_points, seed=pipe.seed)
    out = {"image": img_l, "measured_uv": np.empty((0, 2)), "model_uv": np.empty((0, 2)), "ok": False, "why": ""}
    try:
        st = stereo_points(img_l, img_r, rig, pipe.stereo, roi=surf.roi if pipe.use_roi else None)
    except ImageQualityError:  # the estimator refused this pair too (Sun or glare): draw the image alone
        out["why"] = "refused: saturated"
        return out
    if st.n_points == 0 or surf.n_points == 0:
        return out
    # as the estimator does: ICP, then again on the front surface at the first result
    res, surf = register(st.points_C, pipe.front, rig, q_TC0, r_CT_C0, pipe.icp_config, pipe.n_model_points,
                         passes=2, first_front=surf)
    model_C = res.r_CT_C + surf.points_T @ dcm(res.q_TC)  # p_C = r_CT_C + D_CT X_T, D_CT = D_TC^T
    out.update(measured_uv=rig.project(st.points_C)[0], model_uv=rig.project(model_C)[0], ok=bool(res.ok),
               n_points=st.n_points, residual=float(res.residual))
    return out


def fig14(structure, samples: np.ndarray, images: dict[float, tuple[str, str]], path: Path,
          title: str = "Fig. 14: left images, measured points (blue) and matched model points (red)") -> None:
    """Write a row of panels, one per grabbed image time."""
    block = VisionEstimatorBlock(block_params(VisionEstimatorBlock.spec, structure.component("estimator").params))
    times = sorted(images)
    plt = figure()
    fig, axes = plt.subplots(1, len(times), figsize=(3.6 * len(times), 3.2), squeeze=False)
    t_rec = samples["time"]
    q_est, r_est = vector(samples, "estimator.q_TC_est", 4), vector(samples, "estimator.r_CT_C_est")
    for ax, t in zip(axes[0], times):
        i = int(np.argmin(np.abs(t_rec - t)))
        pts = overlay_points(block, *images[t], q_est[i], r_est[i])
        ax.imshow(pts["image"], cmap="gray", vmin=0, vmax=255)
        ax.scatter(*pts["model_uv"].T, s=1, c="r", alpha=0.5, label="model (after ICP)")
        ax.scatter(*pts["measured_uv"].T, s=1, c="b", alpha=0.5, label="measured (stereo)")
        ax.set_title(f"t = {t:.0f} s" + ("" if pts["ok"] else f" ({pts['why'] or 'ICP failed'})"), fontsize=9)
        ax.set_xticks([]), ax.set_yticks([])
    axes[0][0].legend(loc="lower left", fontsize=7, markerscale=6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)

