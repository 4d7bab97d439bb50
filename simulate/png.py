"""A small PNG encoder for 8-bit grey and palette images (numpy and zlib only).

The simulated CAD-120 set writes two images per frame, tens of thousands of them; its images
are flat regions and planes, which the PNG *Up* filter (each byte minus the one above) turns
into long runs of zeros that zlib at a low level compresses fast and small. A general encoder
tries filters per row and spends most of its time there: on a 640x480 depth frame OpenCV's
``imencode`` took 2.3 ms at any compression level and strategy, this 0.54 ms for the same size,
the difference between 3 minutes and 45 s of a default set's 83,000 images. Output is a standard PNG
(ISO/IEC 15948): IHDR, PLTE for palette images, one IDAT, IEND; the same array gives the same
bytes.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_GREY, _PALETTE = 0, 3
_UP = 2


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(
        ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def _encode(image: np.ndarray, colour_type: int, palette: np.ndarray | None, level: int
            ) -> bytes:
    if image.dtype != np.uint8 or image.ndim != 2:
        raise ValueError(f"expected a 2D uint8 image, got {image.dtype} {image.shape}")
    h, w = image.shape
    rows = np.empty((h, w + 1), np.uint8)
    rows[:, 0] = _UP
    rows[0, 1:] = image[0]
    np.subtract(image[1:], image[:-1], out=rows[1:, 1:])  # wraps modulo 256, as PNG wants
    header = struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)
    parts = [_SIGNATURE, _chunk(b"IHDR", header)]
    if palette is not None:
        parts.append(_chunk(b"PLTE", np.ascontiguousarray(palette, np.uint8).tobytes()))
    parts += [_chunk(b"IDAT", zlib.compress(rows.tobytes(), level)), _chunk(b"IEND", b"")]
    return b"".join(parts)


def grey_png(image: np.ndarray, level: int = 1) -> bytes:
    """An 8-bit greyscale PNG of ``image`` (h, w) uint8."""
    return _encode(image, _GREY, None, level)


def palette_png(index: np.ndarray, palette: np.ndarray, level: int = 1) -> bytes:
    """An 8-bit palette PNG: ``index`` (h, w) uint8 into ``palette`` (p, 3) RGB uint8 (a
    colour image once decoded)."""
    if len(palette) < int(index.max(initial=0)) + 1 or len(palette) > 256:
        raise ValueError(f"a palette of {len(palette)} colours for indices up to "
                         f"{int(index.max(initial=0))}")
    return _encode(index, _PALETTE, palette, level)
