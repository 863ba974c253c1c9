"""Images across FMI ``String`` variables: base64-encoded PNG, lossless.

An 8-bit grey image (``(H, W)`` uint8) becomes the ASCII text of a base64 PNG
(``cv2.imencode``, PNG compression level 1: fast, and still lossless);
16-bit images (depth in mm) are accepted too. Decoding a corrupt or empty
string raises :class:`~rpo.blocks.errors.PortError` with a clear message.
Measured cost: see ``bench/bench_renderer.py`` and ``docs/renderer.md``.
"""

from __future__ import annotations

import base64
import binascii

import cv2
import numpy as np

from rpo.blocks.errors import PortError

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PNG_LEVEL = 1


def encode_image(arr: np.ndarray) -> str:
    """Encode a grey image as base64 PNG text.

    Parameters
    ----------
    arr : (H, W) uint8 or uint16 ndarray
        The image.

    Returns
    -------
    str
        ASCII base64 of the PNG bytes.
    """
    a = np.asarray(arr)
    if a.ndim != 2 or a.dtype not in (np.uint8, np.uint16) or a.size == 0:
        raise PortError(f"encode_image: expected a non-empty (H, W) uint8/uint16 image, got {a.dtype} {a.shape}")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(a), [cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL])
    if not ok:  # pragma: no cover - OpenCV fails only on unsupported input, checked above
        raise PortError(f"encode_image: OpenCV could not encode a {a.dtype} {a.shape} image")
    return base64.b64encode(buf.tobytes()).decode("ascii")


def decode_image(text: str | bytes, name: str = "image") -> np.ndarray:
    """Decode base64 PNG text back to the grey image.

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
        Empty, not base64, not a PNG, or not a grey image.
    """
    if not isinstance(text, (str, bytes)):
        raise PortError(f"{name}: expected an image string, got {type(text).__name__} {text!r:.40}")
    if isinstance(text, str):
        text = text.encode("ascii", errors="replace")
    if not text:
        raise PortError(f"{name}: empty image string (0 bytes)")
    try:
        raw = base64.b64decode(text, validate=True)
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
