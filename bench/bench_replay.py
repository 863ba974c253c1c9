"""Replay throughput: stereo pairs per second, read + rectify + encode, ideal vs distorted rig.

Not a test. Renders ``--pairs`` CG pairs of the default scene (640x480),
saves them as a replay folder twice, once with the ideal calibration (no
rectification: the pair passes through) and once with a distorted one
(``tests/systems/replay_cases.py``'s lens: every pair is remapped), then
times :class:`~rpo.blocks.replay.ReplayBlock` stepping over every pair. The
ratio distorted / ideal is the cost of rectification.

    .venv/bin/python bench/bench_replay.py [--pairs 40] [--codec raw]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rpo.blocks.imagecodec import encode_image
from rpo.blocks.replay import ReplayBlock
from rpo.blocks.scene.calibration import Rectifier, write_calibration
from rpo.renderer.block import CameraBlock
from rpo.systems.images_out import ImageSaver

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "systems"))
from replay_cases import lens  # noqa: E402 - the tests' known distorted rig


class _View:
    def __init__(self, values):
        self.values = values

    def get(self, *names):
        return [self.values[n] for n in names]

    def __getitem__(self, name):
        return self.values[name]


def _record(folder: Path, n: int, codec: str) -> None:
    """``n`` rendered pairs of a slowly turning target, saved as the image saver writes them."""
    cam = CameraBlock({"image_codec": codec})
    saver = ImageSaver(folder, rig=cam.rig)
    saver.on_start([], 0.0, 5.0 * n)
    for k in range(n):
        angle = 0.02 * k
        q = [0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)]
        u = {"r_CT_C": np.array([0.0, -18.0, 0.0]), "q_TC": np.array(q), "sun_C": np.array([0.3, 1.0, 0.4]) / 1.1}
        y = cam.initialize(5.0 * k, u) if k == 0 else cam.step(5.0 * k, 5.0, u)
        values = {**y, **{f"{name}[{i + 1}]": v for name in ("r_CT_C", "q_TC", "sun_C") for i, v in enumerate(u[name])}}
        saver.on_step("camera", 5.0 * k + 5.0, _View(values))
    saver.on_finish(True)


def _pairs_per_second(folder: Path, n: int, codec: str) -> float:
    block = ReplayBlock({"folder": str(folder), "image_codec": codec})
    t0 = time.perf_counter()
    block.initialize(0.0, {})
    for k in range(1, n):
        block.step(5.0 * k, 5.0, {})
    return n / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pairs", type=int, default=40)
    p.add_argument("--codec", default="raw", choices=("raw", "png"))
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ideal = Path(tmp) / "ideal"
        _record(ideal, args.pairs, args.codec)
        distorted = Path(tmp) / "distorted"
        shutil.copytree(ideal, distorted)
        calib = lens(CameraBlock().rig)
        write_calibration(calib, distorted / "calibration.yaml")
        rate_ideal = _pairs_per_second(ideal, args.pairs, args.codec)
        rate_rect = _pairs_per_second(distorted, args.pairs, args.codec)
        rect = Rectifier(calib)
        img = np.zeros((480, 640), np.uint8)
        t0 = time.perf_counter()
        for _ in range(20):
            rect.rectify(img, img)
        rect_ms = 1e3 * (time.perf_counter() - t0) / 20
        enc_ms = 1e3 * min(_time(lambda: encode_image(img, args.codec)) for _ in range(5))
    print(f"{args.pairs} pairs 640x480, codec {args.codec}:")
    print(f"  ideal calibration (read + encode):            {rate_ideal:7.1f} pairs/s")
    print(f"  distorted calibration (read + rectify + enc): {rate_rect:7.1f} pairs/s")
    print(f"  rectify alone {rect_ms:.2f} ms per pair (bicubic remap of both), encode {enc_ms:.2f} ms per image; "
          f"distorted / ideal time {rate_ideal / rate_rect:.2f}x")


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
