"""Image codec: lossless round trip and clear errors on corrupt strings."""

import base64

import numpy as np
import pytest

from rpo.blocks.errors import PortError
from rpo.blocks.imagecodec import decode_image, encode_image


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_round_trip_is_bit_exact(dtype):
    rng = np.random.default_rng(1)
    img = rng.integers(0, np.iinfo(dtype).max, size=(48, 64), endpoint=True).astype(dtype)
    text = encode_image(img)
    assert isinstance(text, str) and text.isascii()
    out = decode_image(text)
    assert out.dtype == dtype and out.shape == img.shape
    np.testing.assert_array_equal(out, img)
    np.testing.assert_array_equal(decode_image(text.encode()), img)  # FMPy gives bytes


@pytest.mark.parametrize("bad, words", [("", "empty"), ("not base64 !!", "base64"),
                                        (base64.b64encode(b"GIF89a....").decode(), "not a PNG")])
def test_corrupt_strings_raise_port_error(bad, words):
    with pytest.raises(PortError, match=words):
        decode_image(bad, name="img_left")


def test_truncated_png_raises_port_error():
    text = encode_image(np.full((40, 40), 7, np.uint8))
    raw = base64.b64decode(text)
    with pytest.raises(PortError, match="img_left"):
        decode_image(base64.b64encode(raw[: len(raw) // 2]).decode(), name="img_left")


def test_encode_rejects_colour_and_float():
    with pytest.raises(PortError):
        encode_image(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(PortError):
        encode_image(np.zeros((4, 4), np.float32))
