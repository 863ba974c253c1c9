"""Where the estimator's far-range attitude error comes from: stereo depth, not ICP or the model.

Not a test (about 20 s on an idle 2-core machine). For random target attitudes at each range,
lit from the camera's side, one stereo pair is rendered and measured **from the true pose**
(so acquisition, the filters and the prediction play no part):

* ``stereo``: the estimator's own measurement (stereo points, two-pass ICP);
* ``true disparity``: the same pixels, reprojected at the renderer's true disparity
  (``fx b / z`` from its depth map), then the same ICP. What is left is ICP, the
  front-surface model and the point sampling;
* ``stereo, window edges out``: stereo points whose SAD window holds a crease or the
  silhouette (the true depth map's Laplacian) dropped, to test whether window mixing at
  edges is the cause.

It also splits the stereo error into its rotation about the line of sight (which a
silhouette term would see) and perpendicular to it.

    .venv/bin/python bench/bench_far_range.py                 # 18.7, 25 and 35 m, 16 poses each
    .venv/bin/python bench/bench_far_range.py --ranges 35 --poses 32
    .venv/bin/python bench/bench_far_range.py --poses 48 --set icp_robust_k=0   # plain least squares
    .venv/bin/python bench/bench_far_range.py --ranges 35 --samples 1 2 3        # area-integrated pixels
    .venv/bin/python bench/bench_far_range.py --ranges 35 --poses 1 --figure docs/img/area_pixels_35m.png
"""

from __future__ import annotations

import argparse
import sys

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

BORESIGHT_C = np.array([0.0, -1.0, 0.0])  # the camera looks along -Y_C (docs/conventions.md)


def _poses(n: int, seed: int):
    """Random target attitudes and Sun directions on the camera's side (a lit view)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = Rotation.random(random_state=rng.integers(1 << 30)).as_quat()
        sun = rng.normal(size=3)
        sun /= np.linalg.norm(sun)
        if np.dot(sun, -BORESIGHT_C) < 0.3:
            sun = sun - 1.5 * BORESIGHT_C
            sun /= np.linalg.norm(sun)
        yield q, sun


def _error_deg(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """Error rotation vector in {C} [deg] of an estimated q_TC against the truth."""
    return np.degrees((Rotation.from_quat(q_true).inv() * Rotation.from_quat(q_est)).as_rotvec())


def at_range(z: float, n: int, seed: int, params: dict | None = None, samples: int = 0) -> dict[str, np.ndarray]:
    """Attitude errors [deg] of the three point sets over ``n`` poses at range ``z`` [m].

    ``params``: more estimator parameters (``--set``), e.g. ``{"stereo_window": 13}``;
    ``samples``: the renderer's sub-samples per pixel side (``--samples``; 0 by range, as the camera).
    """
    from rpo.blocks.estimator.block import VisionEstimatorBlock
    from rpo.blocks.estimator.direct import refine_direct
    from rpo.blocks.estimator.stereo import reproject
    from rpo.renderer.render import Renderer

    ren = Renderer(samples=samples)
    rig, r = ren.rig, z * BORESIGHT_C
    pipe = VisionEstimatorBlock({"r_CT_C0": list(r), "q_TC0": [0.0, 0.0, 0.0, 1.0], **(params or {})}).pipeline
    window = np.ones((pipe.stereo.window, pipe.stereo.window), np.uint8)
    out: dict[str, list] = {"stereo": [], "stereo + direct": [], "true disparity": [], "stereo, window edges out": [],
                            "los": [], "perp": [], "position": []}
    for q, sun in _poses(n, seed):
        frame = ren.render(r, q, sun)
        surf = pipe.front_surface(q, r)
        st = pipe.match(frame.left, frame.right, surf, pipe.nearest_depth(q, r))
        u, v = st.pixels[:, 0].astype(int), st.pixels[:, 1].astype(int)
        depth = frame.depth[v, u]
        on = np.isfinite(depth)
        d_true = np.where(on, rig.fx * rig.baseline / np.where(on, depth, 1.0), st.disparity[v, u])
        p_true = reproject(st.pixels[:, 0], st.pixels[:, 1], d_true, rig) @ np.asarray(rig.D_KC, float)
        dep = np.where(np.isfinite(frame.depth), frame.depth, 1e3).astype(np.float32)
        edge = cv2.dilate((np.abs(cv2.Laplacian(dep, cv2.CV_32F, ksize=3)) > 0.15).astype(np.uint8), window) > 0
        inner = ~edge[v, u]
        for name, pts in (("stereo", st.points_C), ("true disparity", p_true),
                          ("stereo, window edges out", st.points_C[inner])):
            res = pipe.register_points(pts, q, r, surf) if len(pts) >= pipe.icp_config.min_points else None
            e = _error_deg(res.q_TC, q) if res is not None and res.ok else np.full(3, np.nan)
            out[name].append(np.linalg.norm(e))
            if name == "stereo":  # and the estimator's refinement beyond direct_range, from that fit
                d = refine_direct(frame.left, frame.right, pipe.front, rig, res.q_TC, res.r_CT_C) \
                    if res is not None and res.ok else None
                out["stereo + direct"].append(np.linalg.norm(_error_deg(d.q_TC, q)) if d is not None else np.nan)
                out["position"].append(np.linalg.norm(res.r_CT_C - r) if res is not None and res.ok else np.nan)
                out["los"].append(abs(e @ BORESIGHT_C))
                out["perp"].append(np.linalg.norm(e - (e @ BORESIGHT_C) * BORESIGHT_C))
    return {k: np.array(x, float) for k, x in out.items()}


def figure(path: str, z: float, seed: int) -> None:
    """The first pose's left and right crops at range ``z``, point-sampled against 3 x 3 sub-samples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rpo.renderer.render import Renderer

    q, sun = next(_poses(1, seed))
    r = z * BORESIGHT_C
    frames = {n: Renderer(samples=n).render(r, q, sun) for n in (1, 3)}
    rows, cols = np.nonzero(frames[1].mask | frames[1].mask_right)
    r0, r1, c0, c1 = rows.min() - 4, rows.max() + 5, cols.min() - 14, cols.max() + 5
    fig, axes = plt.subplots(2, 2, figsize=(7.0, 7.0 * (r1 - r0) / (c1 - c0) + 0.8))
    for i, n in enumerate((1, 3)):
        for j, (name, img) in enumerate((("left", frames[n].left), ("right", frames[n].right))):
            ax = axes[i, j]
            ax.imshow(img[r0:r1, c0:c1], cmap="gray", vmin=0, vmax=255, interpolation="nearest")
            ax.set_title(f"{name}, {'point-sampled' if n == 1 else '3 x 3 sub-samples'}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle(f"the target at {z:.0f} m, one pixel per square (same pose, Sun, exposure and noise)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    """Print the error of each point set per range."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranges", type=float, nargs="+", default=[18.7, 25.0, 35.0], help="ranges [m]")
    p.add_argument("--poses", type=int, default=16, help="random poses per range")
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--samples", type=int, nargs="+", default=[0],
                   help="the renderer's sub-samples per pixel side (0: by range, the camera's default); "
                        "several: each in turn on the same poses")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="an estimator parameter, e.g. --set icp_robust_k=0 --set stereo_window=13")
    p.add_argument("--figure", metavar="PNG", help="only draw the first pose's crops at the first range, "
                   "point-sampled and 3 x 3 sub-samples, into PNG")
    args = p.parse_args(argv)
    if args.figure:
        figure(args.figure, args.ranges[0], args.seed)
        return 0
    params = {k: float(v) if "." in v or "e" in v else int(v) for k, v in (a.split("=", 1) for a in args.set)}
    print(f"ICP attitude error from the true pose [deg]: median / mean / RMS / max (failed fits); {params or 'defaults'}")
    for z, samples in ((z, s) for z in args.ranges for s in args.samples):
        e = at_range(z, args.poses, args.seed, params, samples)
        print(f"{z:5.1f} m, {samples} sample(s) per pixel side")
        for name in ("stereo", "stereo + direct", "true disparity", "stereo, window edges out"):
            x = e[name]
            print(f"  {name:26s} {np.nanmedian(x):5.2f} / {np.nanmean(x):5.2f} / {np.sqrt(np.nanmean(x * x)):5.2f}"
                  f" / {np.nanmax(x):5.2f}  ({int(np.isnan(x).sum())} failed)")
        pos = e["position"]
        print(f"  stereo position error [m] median / RMS / max {np.nanmedian(pos):.3f} / "
              f"{np.sqrt(np.nanmean(pos * pos)):.3f} / {np.nanmax(pos):.3f}")
        print(f"  stereo error about the line of sight {np.nanmedian(e['los']):.2f}, perpendicular to it "
              f"{np.nanmedian(e['perp']):.2f} (medians)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
