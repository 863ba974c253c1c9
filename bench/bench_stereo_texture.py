"""What texture and the dark-sky gate do for stereo, on rendered pairs.

Run: ``python bench/bench_stereo_texture.py [n_poses]``. Renders the default
target at ~18 m for the poses and sun angles of ``bench_stereo.py`` (same
seed), twice: with the materials' procedural wrinkles and albedo mottling
(the default) and with both switched off (flat-shaded faces; the solar
cells' grid stays, it is geometry of the texture, not noise). Runs the
estimator's default stereo (``stereo_points``) on each and prints the valid
fraction of target pixels and the median / p95 depth error. On the textured
pairs it also runs the stereo with the dark-sky gate off and prints how many
valid pixels then fall off the target (in % of the target's pixels).
Accuracy figures, not timings: they do not depend on machine load.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rpo.blocks.estimator.stereo import StereoConfig, stereo_points  # noqa: E402
from rpo.renderer import materials  # noqa: E402
from rpo.renderer.render import Renderer  # noqa: E402

WRINKLE, MOTTLE = materials.FIELDS.index("wrinkle"), materials.FIELDS.index("mottle")


def poses(n: int, seed: int = 0):
    """The (r_CT_C, q_TC, sun_C) of bench_stereo.py: ~18 m, attitudes and suns spread by ``seed``."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = Rotation.from_rotvec(rng.normal(size=3) * 0.25).as_quat()
        r = np.array([0.0, -18.0, 0.0]) + rng.normal(size=3) * [0.6, 0.7, 0.6]
        sun = np.array([rng.normal() * 0.5, 1.0, rng.normal() * 0.5])
        rng.normal(size=3)  # bench_stereo draws a predicted-pose offset here: keep the streams aligned
        out.append((r, q, sun / np.linalg.norm(sun)))
    return out


def score(frame, config: StereoConfig, rig) -> tuple[float, float, float, float]:
    """Valid fraction on target, median / p95 depth error [m], off-target valid pixels [% of target]."""
    res = stereo_points(frame.left, frame.right, rig, config)
    on, off = res.valid & frame.mask, res.valid & ~frame.mask
    err = np.abs(rig.fx * rig.baseline / res.disparity[on] - frame.depth[on])
    med, p95 = (np.median(err), np.percentile(err, 95)) if err.size else (np.nan, np.nan)
    return on.sum() / frame.mask.sum(), med, p95, 100.0 * off.sum() / frame.mask.sum()


def render_all(ren: Renderer, cases, textured: bool):
    """Render every case, with the procedural texture on or off (restored afterwards)."""
    saved = materials.TABLE.copy()
    try:
        if not textured:
            materials.TABLE[:, [WRINKLE, MOTTLE]] = 0.0  # in place: the renderer holds this array
        return [ren.render(r, q, sun, frame=k) for k, (r, q, sun) in enumerate(cases)]
    finally:
        materials.TABLE[:] = saved


def main(n_poses: int = 6) -> None:
    ren = Renderer()
    cases = poses(n_poses)
    textured, flat = render_all(ren, cases, True), render_all(ren, cases, False)
    contrast = [float(np.std(f.left[f.mask])) for f in (textured[0], flat[0])]
    if not contrast[1] < contrast[0]:
        raise RuntimeError(f"texture switch had no effect (grey-level std {contrast})")
    rows = {
        "textured (default), gate on": [score(f, StereoConfig(), ren.rig) for f in textured],
        "untextured, gate on": [score(f, StereoConfig(), ren.rig) for f in flat],
        "textured, dark-sky gate off": [score(f, StereoConfig(dark_threshold=0), ren.rig) for f in textured],
    }
    print(f"{n_poses} rendered pairs at ~18 m; grey-level std on target {contrast[0]:.1f} textured, "
          f"{contrast[1]:.1f} untextured")
    print(f"{'case':32s} {'valid':>6s} {'med m':>6s} {'p95 m':>6s} {'off-target %':>13s}")
    for name, scores in rows.items():
        valid, med, p95, off = np.nanmean(np.array(scores), axis=0)
        print(f"{name:32s} {valid:6.3f} {med:6.3f} {p95:6.3f} {off:13.2f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
