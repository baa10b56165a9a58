"""A small, fast PNG writer: 8/16-bit grey/RGB/RGBA, tEXt chunks, deflate on all cores.

Why normalkit writes PNG itself: Pillow cannot write 16-bit RGB, OpenCV cannot write text chunks (where
the green convention is kept), and both spend most of their time in adaptive filtering on one core
(0.77 s for a 4096² RGB map here). This writer uses the Sub filter and splits the deflate stream into
independent segments compressed in threads (zlib releases the GIL), joined with sync flushes the way
``pigz`` does; the result is an ordinary single-IDAT PNG that any decoder reads.
"""

from __future__ import annotations

import os
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOR_TYPE = {1: 0, 2: 4, 3: 2, 4: 6}  # channels -> PNG colour type (grey, grey+alpha, RGB, RGBA)


def _sub_filter(rows: NDArray, bpp: int) -> NDArray:
    """PNG filter type 1 (Sub): each byte minus the byte one pixel to the left, modulo 256."""
    h, n = rows.shape
    out = np.empty((h, n + 1), np.uint8)
    out[:, 0] = 1
    out[:, 1:1 + bpp] = rows[:, :bpp]
    np.subtract(rows[:, bpp:], rows[:, :-bpp], out=out[:, 1 + bpp:])  # uint8 arithmetic wraps
    return out


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


def _compressor(level: int):
    """zlib levels 4-9 (small, slow); 1-3 use ISA-L's igzip at the same level when installed (4x faster
    than zlib level 1 here, and smaller); 0 stores."""
    if 1 <= level <= 3:
        try:
            from isal import isal_zlib

            return isal_zlib.compressobj(level, isal_zlib.DEFLATED, -15, 9)
        except ImportError:  # pragma: no cover - isal is a dependency; zlib is the fallback
            pass
    return zlib.compressobj(level, zlib.DEFLATED, -15, 9)


def _adler32(data: memoryview) -> int:
    try:
        from isal import isal_zlib

        return int(isal_zlib.adler32(data)) & 0xFFFFFFFF  # 5x faster than zlib's
    except ImportError:  # pragma: no cover
        return zlib.adler32(data)


def adler32_combine(a1: int, a2: int, len2: int) -> int:
    """The Adler-32 of A + B from those of A and B and the length of B (zlib's adler32_combine)."""
    base = 65521
    rem = len2 % base
    s1 = a1 & 0xFFFF
    s2 = (rem * s1) % base
    s1 = (s1 + (a2 & 0xFFFF) + base - 1) % base
    s2 = (s2 + (a1 >> 16) + (a2 >> 16) + base - rem) % base
    return (s2 << 16) | s1


def _deflate_rows(rows: NDArray, bpp: int, level: int, workers: int) -> bytes:
    """Filter and deflate blocks of rows in threads: no filtered copy of the whole image is ever made.

    Each block is filtered, compressed and check-summed on its own; the deflate streams are joined with
    sync flushes and the Adler-32 values combined, which gives one ordinary zlib stream.
    """
    h, n = rows.shape
    segments = max(1, min(4 * workers, h * (n + 1) // (1 << 20), h))
    bounds = [h * i // segments for i in range(segments + 1)]

    def compress(i: int) -> tuple[bytes, int, int]:
        block = _sub_filter(rows[bounds[i]:bounds[i + 1]], bpp).reshape(-1).data
        c = _compressor(level)
        out = c.compress(block)
        out += c.flush(zlib.Z_FINISH if i == segments - 1 else zlib.Z_SYNC_FLUSH)
        return out, _adler32(block), len(block)

    if segments == 1:
        parts = [compress(0)]
    else:
        with ThreadPoolExecutor(workers) as pool:
            parts = list(pool.map(compress, range(segments)))
    check = parts[0][1]
    for _, a, length in parts[1:]:
        check = adler32_combine(check, a, length)
    # zlib header for a 32K window (0x78) with a check value, then raw deflate, then Adler-32.
    header = bytes([0x78, 0x01 if level <= 1 else 0x9C if level <= 6 else 0xDA])
    return header + b"".join(p for p, _, _ in parts) + struct.pack(">I", check)


def encode_png(image: NDArray, *, compression: int = 1, text: dict[str, str] | None = None) -> bytes:
    """Encode an (H, W) or (H, W, C) uint8/uint16 array as PNG bytes.

    ``compression`` is a zlib-style level 0-9 (1 is fast, 9 is small; see :func:`_compressor`);
    ``text`` becomes tEXt chunks.
    """
    a = np.ascontiguousarray(image)
    if a.ndim == 2:
        a = a[:, :, None]
    h, w, c = a.shape
    if a.dtype not in (np.uint8, np.uint16) or c not in _COLOR_TYPE:
        raise ValueError(f"image: expected uint8/uint16 with 1-4 channels, got {a.dtype} {a.shape}")
    if not 0 <= compression <= 9:
        raise ValueError(f"compression: expected a zlib level 0-9, got {compression}")
    depth = 8 * a.dtype.itemsize
    raw_bytes = a.astype(">u2", copy=False).view(np.uint8) if depth == 16 else a
    rows = raw_bytes.reshape(h, w * c * a.dtype.itemsize)
    idat = _deflate_rows(rows, c * a.dtype.itemsize, compression, os.cpu_count() or 1)
    out = [_SIGNATURE, _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, _COLOR_TYPE[c], 0, 0, 0))]
    for key, value in (text or {}).items():
        out.append(_chunk(b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1")))
    out += [_chunk(b"IDAT", idat), _chunk(b"IEND", b"")]
    return b"".join(out)


def read_png_header(blob: bytes) -> tuple[int, int, int, dict[str, str]]:
    """Return (width, height, colour type, tEXt entries) from the chunks before the first IDAT.

    Raises ``ValueError`` when the bytes are not a PNG or end inside a chunk header.
    """
    if blob[:8] != _SIGNATURE:
        raise ValueError("not a PNG file (bad signature)")
    pos, width, height, color, text = 8, -1, -1, -1, {}
    while pos + 8 <= len(blob):
        length, kind = struct.unpack(">I4s", blob[pos:pos + 8])
        payload = blob[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            if len(payload) < 13:
                raise ValueError("truncated PNG: the file ends inside its IHDR chunk")
            width, height, _, color = struct.unpack(">IIBB", payload[:10])
        elif kind == b"tEXt" and b"\0" in payload:
            key, value = payload.split(b"\0", 1)
            text[key.decode("latin-1")] = value.decode("latin-1")
        elif kind in (b"IDAT", b"IEND"):
            break
        pos += 12 + length
    if width < 0:
        raise ValueError("PNG has no IHDR chunk")
    return width, height, color, text
