"""Images across FMI ``String`` variables, lossless, in one of two codecs.

``"raw"`` (the default): a short ASCII header ``rpoimg1:<dtype>:<H>x<W>:``
followed by the base64 of the pixel bytes (row-major, little-endian). It is
the cheapest lossless text an FMI 2 ``String`` can carry (base64 of raw bytes,
no compression: a 640x480 8-bit image is 410 kB of text), so libcosim and any
other FMI master still run the systems. ``"png"``: the base64 of a PNG
(``cv2.imencode``, compression level 1), for tools that want a string a viewer
can open; it costs several milliseconds more each way (``bench/bench_codec.py``).

An 8-bit grey image (``(H, W)`` uint8) is the normal payload; 16-bit images
(depth in mm) are accepted too. :func:`decode_image` reads either codec (told
apart by the header), and a corrupt or empty string raises
:class:`~rpo.blocks.errors.PortError` with a clear message.
"""

from __future__ import annotations

import base64
import binascii

import cv2
import numpy as np

from rpo.blocks.errors import PortError

try:  # the same bytes as the standard library's base64, 40-50x faster (SIMD): 1.6 -> 0.04 ms per image decoded
    import pybase64 as _b64
except ImportError:  # an FMU run by an interpreter without it (another tool's environment) falls back
    _b64 = base64

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PNG_LEVEL = 1
CODECS = ("raw", "png")
_RAW_TAG = b"rpoimg1:"
_RAW_DTYPES = {"u8": np.dtype("<u1"), "u16": np.dtype("<u2")}
_RAW_MAX_SIDE = 65535  # a header naming a larger image is corrupt, not a request for gigabytes


def encode_image(arr: np.ndarray, codec: str = "raw") -> str:
    """Encode a grey image as ASCII text for an FMI ``String``.

    Parameters
    ----------
    arr : (H, W) uint8 or uint16 ndarray
        The image.
    codec : {"raw", "png"}
        ``"raw"``: header plus base64 of the pixel bytes (fast); ``"png"``:
        base64 of a PNG file.

    Returns
    -------
    str
        The ASCII text.
    """
    a = np.asarray(arr)
    if a.ndim != 2 or a.dtype not in (np.uint8, np.uint16) or a.size == 0:
        raise PortError(f"encode_image: expected a non-empty (H, W) uint8/uint16 image, got {a.dtype} {a.shape}")
    if codec == "raw":
        tag = "u8" if a.dtype == np.uint8 else "u16"
        pixels = np.ascontiguousarray(a, dtype=_RAW_DTYPES[tag]).tobytes()
        return f"rpoimg1:{tag}:{a.shape[0]}x{a.shape[1]}:" + _b64.b64encode(pixels).decode("ascii")
    if codec != "png":
        raise PortError(f"encode_image: codec must be one of {CODECS}, got {codec!r}")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(a), [cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL])
    if not ok:  # pragma: no cover - OpenCV fails only on unsupported input, checked above
        raise PortError(f"encode_image: OpenCV could not encode a {a.dtype} {a.shape} image")
    return _b64.b64encode(buf.tobytes()).decode("ascii")


def decode_image(text: str | bytes, name: str = "image") -> np.ndarray:
    """Decode the text of :func:`encode_image` (either codec) back to the image.

    Parameters
    ----------
    text : str or bytes
        What :func:`encode_image` produced (FMPy's ``getString`` gives bytes).
    name : str
        Variable name for the error message.

    Returns
    -------
    (H, W) uint8 or uint16 ndarray

    Raises
    ------
    PortError
        Empty, not base64, a raw header that does not match its pixels, not
        a PNG, or not a grey image.
    """
    if not isinstance(text, (str, bytes)):
        raise PortError(f"{name}: expected an image string, got {type(text).__name__} {text!r:.40}")
    if isinstance(text, str):
        text = text.encode("ascii", errors="replace")
    if not text:
        raise PortError(f"{name}: empty image string (0 bytes)")
    if text.startswith(_RAW_TAG):
        return _decode_raw(text, name)
    try:
        raw = _b64.b64decode(text, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise PortError(f"{name}: not base64 text ({len(text)} bytes, starting {text[:16]!r}): {exc}") from None
    if not raw.startswith(_PNG_MAGIC):
        raise PortError(f"{name}: decoded {len(raw)} bytes are not a PNG (bad signature {raw[:8]!r})")
    img = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise PortError(f"{name}: corrupt PNG ({len(raw)} bytes), OpenCV could not decode it")
    if img.ndim != 2:
        raise PortError(f"{name}: expected a grey image, got shape {img.shape}")
    return img


def _decode_raw(text: bytes, name: str) -> np.ndarray:
    """The ``rpoimg1:<dtype>:<H>x<W>:<base64>`` form."""
    parts = text.split(b":", 3)
    if len(parts) != 4:
        raise PortError(f"{name}: raw image header incomplete ({text[:40]!r})")
    _, tag, size, payload = parts
    dtype = _RAW_DTYPES.get(tag.decode("ascii", errors="replace"))
    h, _, w = size.partition(b"x")
    if dtype is None or not (h.isdigit() and w.isdigit()) or not (0 < int(h) <= _RAW_MAX_SIDE) \
            or not (0 < int(w) <= _RAW_MAX_SIDE):
        raise PortError(f"{name}: bad raw image header {text[:40]!r} (expected rpoimg1:u8|u16:<H>x<W>:)")
    try:
        raw = _b64.b64decode(payload, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise PortError(f"{name}: raw image payload is not base64 ({len(payload)} bytes): {exc}") from None
    shape = (int(h), int(w))
    expected = shape[0] * shape[1] * dtype.itemsize
    if len(raw) != expected:
        raise PortError(f"{name}: raw image header says {shape[0]}x{shape[1]} {tag.decode()} ({expected} bytes), "
                        f"payload has {len(raw)} bytes")
    # a writable native-order copy: the estimator's OpenCV calls get an ordinary array
    return np.frombuffer(raw, dtype=dtype).reshape(shape).astype(dtype.newbyteorder("="), copy=True)

