"""Image text codecs across FMI: raw (header + base64 pixels) vs base64 PNG.

Not a test: prints ms per 640x480 8-bit image each way for both codecs, and the
ratio PNG / raw, on a rendered stereo image of the default scene; and the raw
codec on the standard library's base64 (the fallback where pybase64 is not
installed) against pybase64, in the same process, with the same text.

    .venv/bin/python bench/bench_codec.py [--repeat 50]
"""

from __future__ import annotations

import argparse
import time

import base64

import numpy as np

import rpo.blocks.imagecodec as codec_module
from rpo.blocks.imagecodec import decode_image, encode_image
from rpo.renderer.block import CameraBlock


def _ms(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` in ms."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=50)
    args = p.parse_args()
    cam = CameraBlock()
    u = {"r_CT_C": np.array([0.0, 0.0, 18.0]), "q_TC": np.array([0.0, 0.0, 0.0, 1.0]),
         "sun_C": np.array([0.0, -0.5, -1.0]) / np.sqrt(1.25)}
    cam.initialize(0.0, u)
    img = cam.last_frame.left
    rows = {}
    fast = codec_module._b64
    for label, codec, b64 in (("raw", "raw", fast), ("png", "png", fast), ("raw, stdlib base64", "raw", base64)):
        codec_module._b64 = b64
        text = encode_image(img, codec)
        assert np.array_equal(decode_image(text), img)
        rows[label] = (_ms(lambda: encode_image(img, codec), args.repeat),
                       _ms(lambda: decode_image(text), args.repeat), len(text))
    codec_module._b64 = fast
    print(f"base64 module of the codec: {fast.__name__}")
    for label, (enc, dec, size) in rows.items():
        print(f"{label:>18}: encode {enc:6.2f} ms, decode {dec:6.2f} ms, {size / 1e3:7.1f} kB of text")
    print(f"png / raw: encode {rows['png'][0] / rows['raw'][0]:.1f}x, decode {rows['png'][1] / rows['raw'][1]:.1f}x "
          f"(target: raw <= 2 ms each way)")
    slow = rows["raw, stdlib base64"]
    print(f"raw, stdlib / {fast.__name__}: encode {slow[0] / rows['raw'][0]:.1f}x, decode {slow[1] / rows['raw'][1]:.1f}x")


if __name__ == "__main__":
    main()
