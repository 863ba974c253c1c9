"""ICP variants on rendered-stereo points, from a 10 deg / 0.5 m pose error.

Run: ``python bench/bench_icp.py [n_poses] [deg] [metres]``. For each pose:
render the default target at ~18 m (renderer.render), stereo with the ROI
(blocks.estimator.stereo), perturb the true pose by ``deg`` about a random
axis and ``metres`` along a random direction, then the front surface at the
perturbed pose and ICP. Prints per variant: ms (front surface + ICP, median),
iterations, median / p90 / max rotation and translation errors, failures
(ok=False, or error > 3 deg or > 0.3 m), and the time ratio against the
paper's point-to-point ICP measured in the same process.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path.home() / ".cache" / "rpo-cosim" / "numba"))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rpo.blocks.estimator.front_surface import FrontSurfaceModel  # noqa: E402
from rpo.blocks.estimator.icp import IcpConfig  # noqa: E402
from rpo.blocks.estimator.registration import register  # noqa: E402
from rpo.blocks.estimator.stereo import StereoConfig, stereo_points  # noqa: E402
from rpo.blocks.frames import angle_between  # noqa: E402
from rpo.renderer.render import Renderer  # noqa: E402

VARIANTS = {
    "point_to_point (paper), T_E 1e-4": (IcpConfig(variant="point_to_point"), 1),
    "point_to_point, T_E 1e-5, T_m 100": (IcpConfig(variant="point_to_point", tolerance=1e-5, max_iterations=100), 1),
    "point_to_point, T_E 1e-5, 2 passes": (IcpConfig(variant="point_to_point", tolerance=1e-5, max_iterations=100), 2),
    "point_to_plane (default: gate 5 x median)": (IcpConfig(), 1),
    "point_to_plane, 2 passes": (IcpConfig(), 2),
    "point_to_plane, 10 % trimmed": (IcpConfig(trim_fraction=0.1), 1),
    "point_to_plane, gate 3 x median": (IcpConfig(gate_k=3.0), 1),
    "point_to_plane + 0.2 point term": (IcpConfig(point_weight=0.2), 1),
}


def main(n_poses: int = 20, deg: float = 10.0, metres: float = 0.5) -> None:
    ren = Renderer()
    rig = ren.rig
    fsm = FrontSurfaceModel(ren.target, 30000)
    rng = np.random.default_rng(1)
    cases = []
    for k in range(n_poses):
        q = Rotation.from_rotvec(rng.normal(size=3) * 0.25).as_quat()
        r = np.array([0.0, -18.0, 0.0]) + rng.normal(size=3) * [0.6, 0.7, 0.6]
        sun = np.array([rng.normal() * 0.5, 1.0, rng.normal() * 0.5])
        fr = ren.render(r, q, sun / np.linalg.norm(sun), frame=k)
        axis = rng.normal(size=3)
        q0 = (Rotation.from_quat(q) * Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(deg))).as_quat()
        dr = rng.normal(size=3)
        r0 = r + dr / np.linalg.norm(dr) * metres
        st = stereo_points(fr.left, fr.right, rig, StereoConfig(), roi=fsm.visible(q0, r0, rig, 10).roi)
        cases.append((q, r, q0, r0, st.points_C))
    print(f"{n_poses} rendered poses at ~18 m, start error {deg} deg / {metres} m, "
          f"{np.median([len(c[4]) for c in cases]):.0f} stereo points, 1000 model points")
    print(f"{'variant':42s} {'ms':>5s} {'x p2p':>6s} {'iter':>5s} {'rot med/p90/max deg':>20s} "
          f"{'pos med/p90/max m':>20s} {'fail':>5s}")
    t_fs = []
    for q, r, q0, r0, P in cases:
        t0 = time.perf_counter()
        fsm.visible(q0, r0, rig, 1000)
        t_fs.append((time.perf_counter() - t0) * 1e3)
    print(f"front surface alone (30000 samples -> 1000 visible, both cameras): {np.median(t_fs):.1f} ms")
    base = None
    for name, (cfg, passes) in VARIANTS.items():
        ms, its, er, et, fail = [], [], [], [], 0
        for q, r, q0, r0, P in cases:
            t0 = time.perf_counter()
            res, _ = register(P, fsm, rig, q0, r0, cfg, passes=passes)
            ms.append((time.perf_counter() - t0) * 1e3)
            its.append(res.iterations)
            er.append(np.degrees(angle_between(res.q_TC, q)))
            et.append(np.linalg.norm(res.r_CT_C - r))
            fail += (not res.ok) or er[-1] > 3.0 or et[-1] > 0.3
        t = np.median(ms)
        base = base or t
        er, et = np.array(er), np.array(et)
        print(f"{name:42s} {t:5.1f} {t / base:6.2f} {np.median(its):5.0f} "
              f"{np.median(er):6.2f}/{np.percentile(er, 90):5.2f}/{er.max():6.2f} "
              f"{np.median(et):6.3f}/{np.percentile(et, 90):5.3f}/{et.max():6.3f} {fail:5d}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[0]) if args else 20, *(float(a) for a in args[1:3]))
