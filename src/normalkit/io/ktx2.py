"""KTX 2.0 files (Khronos): normalkit's block-compressed maps with their mip chain and the green convention in
the key/value data (``normalkit:convention``), written and read by hand from the specification, since no libktx
can be installed on these machines (pyktx needs the C library; Debian 12 ships no KTX-Software).

Layout: identifier, header (vkFormat, typeSize, size, levelCount, no supercompression), index, level index (level
0 first), Data Format Descriptor (one basic block: colour model, linear transfer, block size, samples), key/value
data (KTXorientation "rd", KTXwriter, normalkit:convention), then the levels, smallest first, each aligned to
lcm(texel block size, 4). tests/test_compress.py reads the files with the npm package ktx-parse.
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

from .. import __version__
from ..errors import NormalkitError
from ..maps.compress import BLOCK_BYTES, EncodedLevel
from ._atomic import atomic_path
from .dds import level_size

IDENTIFIER = b"\xabKTX 20\xbb\r\n\x1a\n"
VK_FORMAT = {"bc1": 131, "bc5": 141, "bc7": 145, "rgba8": 37, "rg8": 16}  # *_UNORM(_BLOCK)
FROM_VK = {v: k for k, v in VK_FORMAT.items()}
#: (colour model, [(bit offset, bit length, channel id, upper)]) of each format's DFD basic block
_MODEL = {
    "bc1": (128, [(0, 64, 0, 0xFFFFFFFF)]),  # KHR_DF_MODEL_BC1A, channel COLOR
    "bc5": (131, [(0, 64, 0, 0xFFFFFFFF), (64, 64, 1, 0xFFFFFFFF)]),  # KHR_DF_MODEL_BC5: RED, GREEN
    "bc7": (133, [(0, 128, 0, 0xFFFFFFFF)]),  # KHR_DF_MODEL_BC7
    "rgba8": (1, [(0, 8, 0, 255), (8, 8, 1, 255), (16, 8, 2, 255), (24, 8, 15, 255)]),  # RGBSDA: R, G, B, A
    "rg8": (1, [(0, 8, 0, 255), (8, 8, 1, 255)]),
}


def _dfd(fmt: str) -> bytes:
    model, samples = _MODEL[fmt]
    block = fmt in BLOCK_BYTES
    size = 24 + 16 * len(samples)
    body = struct.pack("<IHH", 0, 2, size)  # vendor 0 / type 0, version 2, block size
    body += struct.pack("<4B", model, 1, 1, 0)  # model, primaries BT.709, transfer LINEAR, flags straight alpha
    body += struct.pack("<4B", *((3, 3, 0, 0) if block else (0, 0, 0, 0)))  # texel block dimensions - 1
    body += struct.pack("<8B", BLOCK_BYTES[fmt] if block else (4 if fmt == "rgba8" else 2), 0, 0, 0, 0, 0, 0, 0)
    for offset, length, channel, upper in samples:
        body += struct.pack("<HBB4BII", offset, length - 1, channel, 0, 0, 0, 0, 0, upper)
    return struct.pack("<I", 4 + len(body)) + body


def _kvd(pairs: dict[str, str]) -> bytes:
    out = b""
    for key in sorted(pairs):
        kv = key.encode() + b"\0" + pairs[key].encode() + b"\0"
        out += struct.pack("<I", len(kv)) + kv + b"\0" * (-len(kv) % 4)
    return out


def ktx2_bytes(levels: list[EncodedLevel], fmt: str, *, convention: str) -> bytes:
    if fmt not in VK_FORMAT:
        raise NormalkitError(f"format: KTX2 holds one of {', '.join(VK_FORMAT)}, got {fmt!r}")
    w, h = levels[0].width, levels[0].height
    n = len(levels)
    dfd = _dfd(fmt)
    kvd = _kvd({"KTXorientation": "rd", "KTXwriter": f"normalkit {__version__}", "normalkit:convention": convention})
    header_len = 12 + 9 * 4 + 4 * 4 + 2 * 8 + n * 24
    dfd_off = header_len
    kvd_off = dfd_off + len(dfd)
    end = kvd_off + len(kvd)
    unit = BLOCK_BYTES.get(fmt, 4 if fmt == "rgba8" else 2)
    align = unit * 4 // math.gcd(unit, 4)
    offsets = [0] * n
    data = b""
    pos = end
    for i in reversed(range(n)):  # smallest level first in the file
        pad = -pos % align
        data += b"\0" * pad
        pos += pad
        offsets[i] = pos
        data += levels[i].data
        pos += len(levels[i].data)
    head = IDENTIFIER + struct.pack("<9I", VK_FORMAT[fmt], 1, w, h, 0, 0, 1, n, 0)
    head += struct.pack("<4I2Q", dfd_off, len(dfd), kvd_off, len(kvd), 0, 0)
    for i, lv in enumerate(levels):
        head += struct.pack("<3Q", offsets[i], len(lv.data), len(lv.data))
    return head + dfd + kvd + data


def write_ktx2(path: str | os.PathLike, levels: list[EncodedLevel], fmt: str, *, convention: str,
               overwrite: bool = False) -> Path:
    blob = ktx2_bytes(levels, fmt, convention=convention)
    with atomic_path(path, overwrite=overwrite) as tmp:
        tmp.write_bytes(blob)
    return Path(path)


def read_ktx2(path: str | os.PathLike, *, max_pixels: int) -> tuple[str, list[EncodedLevel], dict[str, str]]:
    """(format, levels, key/value pairs) of a KTX2 file written with one of normalkit's formats."""
    p = Path(path)
    blob = p.read_bytes()
    if len(blob) < 80 or blob[:12] != IDENTIFIER:
        raise NormalkitError(f"{p}: not a KTX2 file (bad identifier)")
    vk, _, w, h, depth, layers, faces, count, scheme = struct.unpack_from("<9I", blob, 12)
    if vk not in FROM_VK:
        raise NormalkitError(f"{p}: vkFormat {vk} is not one of normalkit's formats ({', '.join(VK_FORMAT)})")
    if scheme != 0 or depth > 1 or layers > 1 or faces != 1:
        raise NormalkitError(f"{p}: supercompressed, 3D, array or cube KTX2 files are not supported")
    if not (1 <= w <= 1 << 15 and 1 <= h <= 1 << 15) or w * h > max_pixels:
        raise NormalkitError(f"{p}: {w}x{h} is over the pixel limit of {max_pixels} (or not a size)")
    count = max(1, count)
    if count > 16 or 80 + count * 24 > len(blob):
        raise NormalkitError(f"{p}: {count} mip levels do not fit the file")
    fmt = FROM_VK[vk]
    dfd_off, dfd_len, kvd_off, kvd_len = struct.unpack_from("<4I", blob, 48)
    for name, off, length in (("dfdByteOffset/dfdByteLength", dfd_off, dfd_len),
                              ("kvdByteOffset/kvdByteLength", kvd_off, kvd_len)):
        if length and (off < 80 + count * 24 or off + length > len(blob)):
            raise NormalkitError(f"{p}: {name} {off}/{length} lie outside the file ({len(blob)} bytes)")
    levels = []
    for i in range(count):
        off, length, _ = struct.unpack_from("<3Q", blob, 80 + 24 * i)
        lw, lh = max(1, w >> i), max(1, h >> i)
        if length != level_size(fmt, lw, lh) or off + length > len(blob):
            raise NormalkitError(f"{p}: level {i} ({lw}x{lh}) has {length} bytes at {off}; the file has {len(blob)}")
        levels.append(EncodedLevel(lw, lh, blob[off:off + length]))
    pairs: dict[str, str] = {}
    pos, stop = kvd_off, kvd_off + kvd_len
    while pos + 4 <= stop:
        (n,) = struct.unpack_from("<I", blob, pos)
        if pos + 4 + n > stop:
            raise NormalkitError(f"{p}: key/value entry at {pos} ({n} bytes) runs past the key/value data")
        kv = blob[pos + 4:pos + 4 + n]
        if b"\0" in kv:
            key, value = kv.split(b"\0", 1)
            pairs[key.decode("utf-8", "replace")] = value.rstrip(b"\0").decode("utf-8", "replace")
        pos += 4 + n + (-n % 4)
    return fmt, levels, pairs
