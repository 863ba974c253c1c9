"""Image codec: lossless round trip and clear errors on corrupt strings."""

import base64

import numpy as np
import pytest

from rpo.blocks.errors import PortError
from rpo.blocks.imagecodec import decode_image, encode_image


@pytest.mark.parametrize("codec", ["raw", "png"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_round_trip_is_bit_exact(dtype, codec):
    rng = np.random.default_rng(1)
    img = rng.integers(0, np.iinfo(dtype).max, size=(48, 64), endpoint=True).astype(dtype)
    text = encode_image(img, codec)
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


def test_raw_is_the_default_and_carries_shape_and_dtype_in_its_header():
    img = np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000
    text = encode_image(img)
    assert text.startswith("rpoimg1:u16:3x4:")
    # the payload is the little-endian pixel bytes, row-major: independent decode
    payload = base64.b64decode(text.split(":", 3)[3])
    np.testing.assert_array_equal(np.frombuffer(payload, "<u2").reshape(3, 4), img)
    out = decode_image(text)
    assert out.flags.writeable and out.dtype == np.uint16
    assert encode_image(img, "png").startswith(base64.b64encode(b"\x89PNG").decode()[:4])


@pytest.mark.parametrize("bad, words", [
    ("rpoimg1:u8:3x4", "incomplete"),
    ("rpoimg1:f32:3x4:AAAA", "bad raw image header"),
    ("rpoimg1:u8:0x4:", "bad raw image header"),
    ("rpoimg1:u8:99999x4:AAAA", "bad raw image header"),
    ("rpoimg1:u8:3x4:!!!!", "not base64"),
    ("rpoimg1:u8:3x4:" + base64.b64encode(bytes(11)).decode(), "payload has 11 bytes"),
])
def test_corrupt_raw_strings_raise_port_error_naming_the_variable(bad, words):
    with pytest.raises(PortError, match=words) as exc:
        decode_image(bad, name="img_right")
    assert str(exc.value).startswith("img_right") and "\n" not in str(exc.value)


def test_unknown_codec_is_refused():
    with pytest.raises(PortError, match="codec"):
        encode_image(np.zeros((2, 2), np.uint8), "jpeg")



@pytest.mark.parametrize("codec", ["raw", "png"])
def test_standard_library_fallback_writes_and_reads_the_same_text(codec, monkeypatch):
    """An FMU in an interpreter without pybase64 falls back to ``base64``: the strings must not change."""
    import rpo.blocks.imagecodec as codec_module

    img = np.random.default_rng(3).integers(0, 255, size=(30, 41), endpoint=True).astype(np.uint8)
    fast = encode_image(img, codec)
    monkeypatch.setattr(codec_module, "_b64", base64)
    assert encode_image(img, codec) == fast
    np.testing.assert_array_equal(decode_image(fast), img)
    with pytest.raises(PortError, match="base64"):
        decode_image(fast[:-3] + "!!!")


def test_raw_payload_with_a_bad_character_is_refused():
    text = encode_image(np.full((8, 8), 200, np.uint8))
    with pytest.raises(PortError, match="img_right.*not base64"):
        decode_image(text[:-4] + "*" + text[-3:], name="img_right")
