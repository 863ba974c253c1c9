"""Benchmark: ms per 640x480 stereo pair (images + depth), both back ends, codec.

    python bench/bench_renderer.py [--n 21] [--against REV]

Prints the start-up cost (import + kernel load/compile, first pair), the
median ms per pair for the numba rasteriser (chosen) and the embree ray
caster (alternative) in the same process, their ratio, the pair with
area-integrated pixels (``samples`` 3 x 3) at 18 and 35 m, and the default
codec's encode/decode cost per image. Set OMP_WAIT_POLICY=PASSIVE (done by the
renderer) and compare numbers only within one run: the machines are noisy.
``--against REV`` also times, back to back in this process (CPU best of N,
alternating), the pair with the kernels of git revision ``REV`` (e.g.
``4c03476``, before the baked texture) called as that revision's renderer
called them.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

POSE = (np.array([0.0, -18.0, 0.0]), np.array([0.05, 0.1, 0.02, 0.99]), np.array([0.3, 1.0, 0.5]))


def _median_ms(fn, n: int) -> float:
    times = []
    for i in range(n):
        t = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def _cpu_best_ms(fn, n: int) -> float:
    best = float("inf")
    for _ in range(n):
        t = time.process_time()  # both threads' CPU: steadier than wall time on a loaded machine
        fn()
        best = min(best, time.process_time() - t)
    return 1e3 * best


def _stages(renderer, n: int) -> None:
    """CPU ms of the raster back end's stages; the rest of a pair is shading, Sun and sensor."""
    from rpo.renderer.lighting import sun_in_T
    from rpo.renderer.render import camera_pose
    b, (r, q, sun) = renderer.backend, POSE
    R, t = camera_pose(renderer.rig, r, q, 0)
    pair = _cpu_best_ms(lambda: renderer.render(*POSE), n)
    smap = _cpu_best_ms(lambda: b.prepare(sun_in_T(sun, q)), n)
    view = _cpu_best_ms(lambda: b.view(R, t), n)
    print(f"CPU best of {n}: pair {pair:.1f} ms = shadow map {smap:.1f} + 2 x view (raster + G-buffer) {view:.1f} "
          f"+ shading, Sun and sensor {pair - smap - 2 * view:.1f} ms")


class _OldShade:
    """Kernels of an older revision, ``shade`` called as that revision called it (no baked texture)."""

    def __init__(self, module):
        self.m = module

    def __getattr__(self, name):
        return getattr(self.m, name)

    def shade(self, depth, fbuf, lit, R_Tcam, o_T, intr, face_n, face_mat, table, tex, sun_T, ambient, out):
        self.m.shade(np.where(fbuf >= 0, depth, 0.0), fbuf, lit, R_Tcam, o_T, intr, face_n, face_mat, table,
                     sun_T, ambient, out)


def _against(renderer, rev: str, n: int) -> None:
    """CPU best of ``n`` per pair, alternating this tree's kernels and those of revision ``rev``."""
    src = subprocess.run(["git", "show", f"{rev}:renderer/kernels.py"], capture_output=True, check=True,
                         cwd=Path(__file__).resolve().parent.parent).stdout
    path = Path(tempfile.mkdtemp()) / f"old_kernels_{rev}.py"
    path.write_bytes(src)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    old = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
    old = _OldShade(old)
    b = renderer.backend
    new = (renderer.k, b.k, b.rk)
    kits = {rev: (old, old, old), "this tree": new}
    best = dict.fromkeys(kits, float("inf"))
    for i in range(n + 1):  # the first round compiles the old kernels (temporary path: cold cache)
        for name, (k, bk, brk) in kits.items():
            renderer.k, b.k, b.rk = k, bk, brk
            t = time.process_time()
            renderer.render(*POSE, frame=i)
            if i:
                best[name] = min(best[name], time.process_time() - t)
    renderer.k, b.k, b.rk = new
    print(f"back to back, CPU best of {n} per pair: {rev} {1e3 * best[rev]:.1f} ms -> this tree "
          f"{1e3 * best['this tree']:.1f} ms")


def _area(target, n: int) -> None:
    """ms per pair with area-integrated pixels (``samples``) against one sample, at 18 m and 35 m."""
    from rpo.renderer.render import Renderer

    for r in (POSE[0], np.array([0.0, -35.0, 0.0])):
        ms = {}
        for samples in (1, 3):
            ren = Renderer(target=target, samples=samples)
            ren.render(r, *POSE[1:], frame=0)
            ms[samples] = _median_ms(lambda i, ren=ren: ren.render(r, *POSE[1:], frame=i), n)
        print(f"area pixels at {np.linalg.norm(r):4.1f} m     : 1 sample {ms[1]:6.1f} ms/pair, 3 x 3 {ms[3]:6.1f} "
              f"ms/pair ({ms[3] / ms[1]:.1f}x)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=21, help="repetitions (median)")
    ap.add_argument("--against", metavar="REV", help="also time the kernels of git revision REV, back to back")
    args = ap.parse_args(argv)
    n = args.n

    t0 = time.perf_counter()
    from rpo.blocks.imagecodec import decode_image, encode_image
    from rpo.renderer.render import Renderer
    raster = Renderer(backend="raster")
    t1 = time.perf_counter()
    first = raster.render(*POSE, frame=0)
    t2 = time.perf_counter()
    print(f"start-up: import + kernel load {1e3 * (t1 - t0):.0f} ms, first pair {1e3 * (t2 - t1):.0f} ms "
          f"(numba cache warm if ~<1 s; cold compile is ~10 s)")
    if args.against:  # before embree starts: its idle worker threads spin and count in this process's CPU
        _against(raster, args.against, n)
    rays = Renderer(target=raster.target, backend="rays")
    rays.render(*POSE, frame=0)

    ms_raster = _median_ms(lambda i: raster.render(*POSE, frame=i), n)
    ms_rays = _median_ms(lambda i: rays.render(*POSE, frame=i), n)
    ms_raster2 = _median_ms(lambda i: raster.render(*POSE, frame=i), n)  # again: drift check
    print(f"numba z-buffer + shadow map : {ms_raster:6.1f} ms/pair (repeat {ms_raster2:.1f})")
    print(f"embree rays in bbox + shadow: {ms_rays:6.1f} ms/pair")
    print(f"ratio rays / raster         : {ms_rays / min(ms_raster, ms_raster2):.2f}")
    _stages(raster, n)
    _area(raster.target, n)

    text = encode_image(first.left)
    ms_enc = _median_ms(lambda i: encode_image(first.left), n)
    ms_dec = _median_ms(lambda i: decode_image(text), n)
    print(f"encode (default codec)      : {ms_enc:6.2f} ms/image ({len(text) / 1024:.0f} KiB of text)")
    print(f"decode (default codec)      : {ms_dec:6.2f} ms/image")
    print(f"target fraction of image    : {first.mask.mean():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
