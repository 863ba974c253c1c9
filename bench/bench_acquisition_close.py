"""Close-range acquisition (issue 11, 6-10 m): right / confidently wrong / ambiguous per variant.

    python bench/bench_acquisition_close.py [n_pairs] [lo_m] [hi_m]

Renders ``n_pairs`` (default 40) stereo pairs once, at a range uniform in
[lo_m, hi_m] (default 6-10 m) along the boresight, a random attitude, the Sun
at least 60 deg off the boresight, and gives every variant the same pairs
with a random attitude prior and a position prior 1.5 m per axis off:

* ``unpadded``: the stereo crop clipped at the image edge (before c9ada78),
  the acquisition without slides or twins;
* ``padded``: the zero-padded crop, the acquisition without slides or twins;
* ``default``: the padded crop, slides and box twins (the estimator's default).

Right: within 3 deg and 0.3 m of the truth; wrong: reported ``ok`` beyond
that. CPU time is the process time of the stereo match plus the acquisition
(median, max) on this machine, one pair after another in one process.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

import rpo.blocks.estimator.stereo as stereo_module
from rpo.blocks.estimator.block import VisionEstimatorBlock
from rpo.blocks.estimator.stereo_roi import crop_pair, crop_slices
from rpo.blocks.frames import angle_between
from rpo.renderer.render import Renderer


def _unpadded(left, right, roi, config):
    rows, cols, (v0, v1), (u0, u1) = crop_slices(roi, config, left.shape)
    return left[rows, cols], right[rows, cols], (v0 - rows.start, u0 - cols.start), (v0, v1), (u0, u1)


def cases(n: int, lo: float, hi: float) -> list[dict]:
    """Rendered pairs with their truth and priors (seeded)."""
    ren, out = Renderer(), []
    for k in range(n):
        rng = np.random.default_rng(1100 + k)
        r = np.array([0.0, -rng.uniform(lo, hi), 0.0])
        q = Rotation.random(random_state=600 + k).as_quat()
        sun = rng.normal(size=3)
        sun /= np.linalg.norm(sun)
        if np.degrees(np.arccos(np.clip(-sun[1], -1.0, 1.0))) < 60.0:  # the boresight is -Y_C
            sun = -sun
        fr = ren.render(r, q, sun)
        out.append(dict(left=fr.left, right=fr.right, q=q, r=r, prior_r=r + rng.normal(0.0, 1.5, 3),
                        prior_q=Rotation.random(random_state=950 + k).as_quat()))
    return out


def run(variant: str, data: list[dict]) -> str:
    """One variant over the pairs: its counts and CPU times."""
    p = VisionEstimatorBlock().pipeline
    if variant != "default":
        p.acquisition.config = dataclasses.replace(p.acquisition.config, n_twins=0, slides=0)
    stereo_module.crop_pair = _unpadded if variant == "unpadded" else crop_pair
    right = wrong = 0
    cpu = []
    for c in data:
        z_near = max(float(np.linalg.norm(c["prior_r"])) - p.front.radius - 3.0, 1.0)  # as MeasurementPipeline.acquire
        t0 = time.process_time()
        st = p.match(c["left"], c["right"], None, z_near)
        a = p.acquisition.acquire(st.points_C, c["prior_q"], c["prior_r"])
        cpu.append(time.process_time() - t0)
        good = np.degrees(angle_between(a.q_TC, c["q"])) < 3.0 and np.linalg.norm(a.r_CT_C - c["r"]) < 0.3
        right += a.ok and good
        wrong += a.ok and not good
    stereo_module.crop_pair = crop_pair
    n = len(data)
    return (f"{variant:9s} right {right:3d}  wrong {wrong:3d}  ambiguous/failed {n - right - wrong:3d} of {n}   "
            f"CPU median {np.median(cpu):.2f} s  max {max(cpu):.2f} s")


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    lo = float(sys.argv[2]) if len(sys.argv) > 2 else 6.0
    hi = float(sys.argv[3]) if len(sys.argv) > 3 else 10.0
    data = cases(n, lo, hi)
    for v in ("unpadded", "padded", "default"):
        print(run(v, data), flush=True)
