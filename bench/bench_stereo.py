"""Stereo variants side by side with OpenCV's StereoSGBM on rendered pairs.

Run: ``python bench/bench_stereo.py [n_poses] [repeats]``. Renders the default
target at ~18 m for a few poses and sun angles (renderer.render), runs every
variant on the same pairs, and prints ms per pair (median over repeats and
poses), the valid fraction of target pixels, median / p95 depth error [m] and
the bad-pixel (> 1 px) rate, with the time ratio against SGBM measured in
the same process.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path.home() / ".cache" / "rpo-cosim" / "numba"))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rpo.blocks.estimator.front_surface import FrontSurfaceModel  # noqa: E402
from rpo.blocks.estimator.stereo import StereoConfig, stereo_points  # noqa: E402
from rpo.renderer.render import Renderer  # noqa: E402


def sgbm_points(left, right, rig, config, roi=None):
    """OpenCV StereoSGBM (5x5, P1/P2 as OpenCV's sample) + the same dark-sky and depth gates."""
    sgbm = cv2.StereoSGBM.create(minDisparity=0, numDisparities=config.num_disparities, blockSize=5,
                                 P1=8 * 25, P2=32 * 25, uniquenessRatio=10, disp12MaxDiff=1,
                                 mode=cv2.STEREO_SGBM_MODE_SGBM)
    d = sgbm.compute(left, right).astype(np.float32) / 16.0
    d[(d <= 0) | (left < config.dark_threshold)] = 0.0
    with np.errstate(divide="ignore"):
        z = rig.fx * rig.baseline / d
    d[(z < config.z_min) | (z > config.z_max)] = 0.0
    return d, d > 0


def scores(disp, valid, depth, mask, rig):
    v = valid & mask
    if not v.any():
        return 0.0, np.nan, np.nan, np.nan
    ez = np.abs(rig.fx * rig.baseline / disp[v] - depth[v])
    ed = np.abs(disp[v] - rig.fx * rig.baseline / depth[v])
    return v.sum() / mask.sum(), np.median(ez), np.percentile(ez, 95), np.mean(ed > 1.0)


def main(n_poses: int = 6, repeats: int = 5) -> None:
    ren = Renderer()
    rig = ren.rig
    fsm = FrontSurfaceModel(ren.target, 20000)
    rng = np.random.default_rng(0)
    pairs = []
    for k in range(n_poses):
        q = Rotation.from_rotvec(rng.normal(size=3) * 0.25).as_quat()
        r = np.array([0.0, -18.0, 0.0]) + rng.normal(size=3) * [0.6, 0.7, 0.6]
        sun = np.array([rng.normal() * 0.5, 1.0, rng.normal() * 0.5])
        fr = ren.render(r, q, sun / np.linalg.norm(sun), frame=k)
        pairs.append((fr, fsm.visible(q, r + rng.normal(size=3) * 0.2, rig, 10).roi))

    variants = {
        "BM xsobel + LR + median + gate (default)": (StereoConfig(), False),
        "  same, ROI from predicted pose": (StereoConfig(), True),
        "BM xsobel, no LR, no median": (StereoConfig(lr_max_diff=-1, median_ksize=0), False),
        "BM LoG s0.7 g0.5 + LR + median + gate": (StereoConfig(prefilter="log"), False),
        "BM LoG s1.0 g4 + LR + median + gate": (StereoConfig(prefilter="log", log_sigma=1.0, log_gain=4.0), False),
        "BM normalized + LR + median + gate": (StereoConfig(prefilter="normalized"), False),
        "BM xsobel + LoG-energy mask 15": (StereoConfig(log_energy_min=15.0), False),
        "StereoSGBM 5x5 + gate (baseline)": (None, False),
    }
    # interleaved (repeat, pair, variant) so machine noise hits every variant alike
    times = {name: [] for name in variants}
    sc = {name: [] for name in variants}
    for rep in range(repeats):
        for fr, roi in pairs:
            for name, (cfg, use_roi) in variants.items():
                t0 = time.perf_counter()
                if cfg is None:
                    disp, valid = sgbm_points(fr.left, fr.right, rig, StereoConfig())
                else:
                    res = stereo_points(fr.left, fr.right, rig, cfg, roi=roi if use_roi else None)
                    disp, valid = res.disparity, res.valid
                times[name].append(time.perf_counter() - t0)
                if rep == 0:
                    sc[name].append(scores(disp, valid, fr.depth, fr.mask, rig))
    rows = {name: (np.median(times[name]) * 1e3, *np.nanmean(np.array(sc[name]), axis=0)) for name in variants}
    base = rows["StereoSGBM 5x5 + gate (baseline)"][0]
    print(f"{n_poses} rendered pairs at ~18 m, {repeats} repeats, cv2 threads {cv2.getNumThreads()}")
    print(f"{'variant':44s} {'ms':>6s} {'x SGBM':>7s} {'valid':>6s} {'med m':>6s} {'p95 m':>6s} {'bad>1px':>8s}")
    for name, (ms, valid, med, p95, bad) in rows.items():
        print(f"{name:44s} {ms:6.1f} {ms / base:7.2f} {valid:6.3f} {med:6.3f} {p95:6.3f} {100 * bad:7.2f}%")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
