"""PNG files written with the standard library (zlib and struct), so that `jaxnorm render`
writes its pictures on a plain install, without Pillow.

The file is what the PNG specification (ISO/IEC 15948, W3C PNG 2nd edition) calls an 8-bit
truecolour image: signature, `IHDR`, one zlib `IDAT`, `IEND`, each chunk with its CRC-32,
every scanline with filter type 0 (none).
"""

import struct
import zlib

import numpy as np

_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind: bytes, payload: bytes) -> bytes:
    """One chunk: length, type, data, CRC-32 of type and data (big-endian)."""
    crc = zlib.crc32(payload, zlib.crc32(kind)) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", crc)


def png_bytes(pixels: np.ndarray) -> bytes:
    """The PNG file of an RGB image.

    **Arguments:**

    - `pixels`: `(H, W, 3)` uint8, row 0 at the top (the renderer's convention and PNG's).

    **Returns:**

    The file's bytes.
    """
    pixels = np.asarray(pixels)
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] != 3:
        raise ValueError(f"Expected an (H, W, 3) uint8 image; got {pixels.shape} {pixels.dtype}.")
    height, width = pixels.shape[:2]
    if width < 1 or height < 1:
        raise ValueError(f"A PNG needs at least 1x1 pixels; got {width}x{height}.")
    # Each scanline starts with its filter type byte (0: the raw bytes follow).
    rows = np.concatenate([np.zeros((height, 1), np.uint8), pixels.reshape(height, 3 * width)], 1)
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8 bits, RGB, no interlace
    return (
        _SIGNATURE
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + _chunk(b"IEND", b"")
    )


def write_png(path: str, image) -> None:
    """Write a linear RGB image `(H, W, 3)` of floats (the renderer's output) to `path` as an
    8-bit PNG: values clipped to `[0, 1]`, times 255, rounded to the nearest integer (no gamma
    curve is applied)."""
    pixels = np.clip(np.asarray(image, dtype=np.float64), 0, 1)
    data = png_bytes(np.round(pixels * 255).astype(np.uint8))
    with open(path, "wb") as file:
        file.write(data)
