"""DDS files (DirectDraw Surface with the DX10 header extension): writing normalkit's block-compressed maps and
reading them (and the common legacy FourCC forms: DXT1, ATI2/BC5U) back.

Layout (Microsoft's "DDS" programming guide): "DDS " magic, DDS_HEADER (124 bytes, with DDS_PIXELFORMAT), for
formats without a FourCC of their own DDS_HEADER_DXT10 (20 bytes: DXGI format, 2D, array size 1), then every mip
level's data, largest first. BC1 and BC5 are written with their classic FourCC ("DXT1", "ATI2"), which every
reader knows (NVIDIA Texture Tools 2 reads no DX10 header); BC7, RGBA8 and RG8 with the DX10 header. DDS has no
place for the green convention: the encoder's report says it.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

from ..errors import NormalkitError
from ..maps.compress import BLOCK_BYTES, FORMATS, EncodedLevel
from ._atomic import atomic_path

DXGI = {"bc1": 71, "bc5": 83, "bc7": 98, "rgba8": 28, "rg8": 49}  # *_UNORM
FROM_DXGI = {v: k for k, v in DXGI.items()} | {72: "bc1", 84: "bc5", 99: "bc7", 29: "rgba8"}  # and _SRGB/_TYPELESS
LEGACY = {b"DXT1": "bc1", b"ATI2": "bc5", b"BC5U": "bc5"}
_DDSD = {"caps": 0x1, "height": 0x2, "width": 0x4, "pitch": 0x8, "pixelformat": 0x1000, "mipmapcount": 0x20000,
         "linearsize": 0x80000}
_CAPS_TEXTURE, _CAPS_COMPLEX, _CAPS_MIPMAP = 0x1000, 0x8, 0x400000
_DDPF_FOURCC = 0x4
MAX_SIDE = 1 << 15


def level_size(fmt: str, width: int, height: int) -> int:
    if fmt in BLOCK_BYTES:
        return max(1, (width + 3) // 4) * max(1, (height + 3) // 4) * BLOCK_BYTES[fmt]
    return width * height * (4 if fmt == "rgba8" else 2)


def dds_bytes(levels: list[EncodedLevel], fmt: str) -> bytes:
    if fmt not in DXGI:
        raise NormalkitError(f"format: DDS holds one of {', '.join(DXGI)}, got {fmt!r}")
    w, h = levels[0].width, levels[0].height
    mips = len(levels) > 1
    flags = _DDSD["caps"] | _DDSD["height"] | _DDSD["width"] | _DDSD["pixelformat"]
    flags |= _DDSD["mipmapcount"] if mips else 0
    compressed = fmt in BLOCK_BYTES
    flags |= _DDSD["linearsize"] if compressed else _DDSD["pitch"]
    pitch = level_size(fmt, w, h) if compressed else w * (4 if fmt == "rgba8" else 2)
    fourcc = {"bc1": b"DXT1", "bc5": b"ATI2"}.get(fmt, b"DX10")
    pixelformat = struct.pack("<II4s5I", 32, _DDPF_FOURCC, fourcc, 0, 0, 0, 0, 0)
    caps = _CAPS_TEXTURE | ((_CAPS_COMPLEX | _CAPS_MIPMAP) if mips else 0)
    header = struct.pack("<7I44x", 124, flags, h, w, pitch, 0, len(levels)) + pixelformat + \
        struct.pack("<5I", caps, 0, 0, 0, 0)
    dx10 = struct.pack("<5I", DXGI[fmt], 3, 0, 1, 0) if fourcc == b"DX10" else b""
    return b"DDS " + header + dx10 + b"".join(lv.data for lv in levels)


def write_dds(path: str | os.PathLike, levels: list[EncodedLevel], fmt: str, *, overwrite: bool = False) -> Path:
    """Write the levels (largest first) of a map encoded as ``fmt``, atomically."""
    blob = dds_bytes(levels, fmt)
    with atomic_path(path, overwrite=overwrite) as tmp:
        tmp.write_bytes(blob)
    return Path(path)


def read_dds(path: str | os.PathLike, *, max_pixels: int) -> tuple[str, list[EncodedLevel]]:
    """(format, levels) of a DDS file; every size checked against the file before any pixel is decoded."""
    p = Path(path)
    blob = p.read_bytes()
    if len(blob) < 128 or blob[:4] != b"DDS " or struct.unpack_from("<I", blob, 4)[0] != 124:
        raise NormalkitError(f"{p}: not a DDS file (bad header)")
    _, flags, h, w, _, depth, count = struct.unpack_from("<7I", blob, 4)
    pf_flags, fourcc = struct.unpack_from("<I4s", blob, 80)
    offset = 128
    if not pf_flags & _DDPF_FOURCC:
        raise NormalkitError(f"{p}: uncompressed DDS without a DX10 header is not supported")
    if fourcc == b"DX10":
        if len(blob) < 148:
            raise NormalkitError(f"{p}: truncated DDS (no DX10 header)")
        dxgi, dim, _, array = struct.unpack_from("<4I", blob, 128)
        offset = 148
        if dxgi not in FROM_DXGI or dim != 3 or array != 1:
            raise NormalkitError(f"{p}: DXGI format {dxgi} (dimension {dim}, array {array}) is not one of normalkit's "
                                 f"2D formats ({', '.join(FORMATS)})")
        fmt = FROM_DXGI[dxgi]
    elif fourcc in LEGACY:
        fmt = LEGACY[fourcc]
    else:
        raise NormalkitError(f"{p}: DDS FourCC {fourcc!r} is not supported")
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE) or w * h > max_pixels:
        raise NormalkitError(f"{p}: {w}x{h} is over the pixel limit of {max_pixels} (or not a size)")
    count = count if flags & _DDSD["mipmapcount"] and count else 1
    if count > 16:
        raise NormalkitError(f"{p}: {count} mip levels")
    levels = []
    for _ in range(count):
        n = level_size(fmt, w, h)
        if offset + n > len(blob):
            raise NormalkitError(f"{p}: truncated DDS: a {w}x{h} level needs {n} bytes at offset {offset}, the file "
                                 f"has {len(blob)}")
        levels.append(EncodedLevel(w, h, blob[offset:offset + n]))
        offset += n
        w, h = max(1, w // 2), max(1, h // 2)
    return fmt, levels
