"""Block compression of normal maps, the way engines ship them, with the angular error it costs.

Formats (``FORMATS``): ``bc5`` (two channels: X and Y, Z rebuilt as sqrt(1 - x² - y²) by the reader, as a shader
does), ``bc7`` and ``bc1`` (RGB), and the uncompressed ``rgba8`` and ``rg8``. BC5 is normalkit's own encoder
(:mod:`normalkit.maps._bc5`: endpoints searched per block for the angle a shader sees, from the float map, its
error measured in the same pass); BC1 and BC7 are etcpak's (bc7enc's encoder inside it). Decoding for the report
and for reading files back is texture2ddecoder's (Perfare's decoders), a second implementation nobody here wrote;
the BC5 encoder's palette and its measured error are tested equal to that decoder's. Each mip level is encoded
from normalkit's renormalised mip chain (``mip_chain``); levels smaller than a block are padded by repeating edges.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from ..codec import encode, reconstruct_z, renormalize
from ..errors import NormalkitError

FORMATS = ("bc5", "bc7", "bc1", "rgba8", "rg8")
QUALITIES = ("fast", "normal", "best")
#: bits per texel of each format
BITS_PER_TEXEL = {"bc5": 8, "bc7": 8, "bc1": 4, "rgba8": 32, "rg8": 16}
BLOCK_BYTES = {"bc5": 16, "bc7": 16, "bc1": 8}


@dataclass
class LevelReport:
    level: int
    width: int
    height: int
    mean_deg: float
    p99_deg: float
    max_deg: float
    bits_per_texel: int
    encode_seconds: float


@dataclass
class EncodedLevel:
    width: int
    height: int
    data: bytes


def _lib(name: str):
    """etcpak / texture2ddecoder, or a NormalkitError that says how to get them."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError:
        raise NormalkitError(f"block compression needs {name}: pip install 'normalkit[compress]'") from None


def _rgba8(normals: NDArray, y: str = "opengl") -> NDArray:
    """(H, W, 4) uint8: the 8-bit encoding of the map in convention ``y`` (rounding and DirectX's flip as
    docs/conventions.md: the same texels a PNG holds), alpha 255."""
    n = encode(np.ascontiguousarray(normals, np.float32), bits=8, y=y)
    out = np.empty(n.shape[:2] + (4,), np.uint8)
    out[..., :3] = n
    out[..., 3] = 255
    return out


def _padded(a: NDArray) -> NDArray:
    """Edges repeated up to a multiple of 4 texels on each side (block encoders take whole blocks)."""
    h, w = a.shape[:2]
    return np.pad(a, ((0, -h % 4), (0, -w % 4), (0, 0)), mode="edge")


def _bc7_params(quality: str):
    etcpak = _lib("etcpak")
    p = etcpak.BC7CompressBlockParams()
    p.init_linear_weights()  # normal maps are data: no perceptual weighting
    p.m_perceptual = False
    p.m_uber_level = {"fast": 0, "normal": 1, "best": 4}[quality]
    p.m_max_partitions = {"fast": 0, "normal": 16, "best": 64}[quality]
    return p


def encode_level(normals: NDArray, fmt: str, *, quality: str = "normal", alpha: NDArray | None = None,
                 y: str = "opengl") -> bytes:
    """One level, (H, W, 3) float Y+ unit vectors, as the bytes of ``fmt`` (blocks row by row) in convention ``y``.
    ``alpha`` (H, W) in [0, 1] goes into the alpha channel of rgba8 and bc7 (the Toksvig variance)."""
    if fmt not in FORMATS:
        raise NormalkitError(f"format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if quality not in QUALITIES:
        raise NormalkitError(f"quality: expected one of {', '.join(QUALITIES)}, got {quality!r}")
    if fmt == "bc5":  # normalkit's own encoder (maps/_bc5.py), from the float x and y
        from ..conventions import GreenChannel, parse_green
        from ._bc5 import encode_bc5

        return encode_bc5(normals, quality, directx=parse_green(y) is GreenChannel.DIRECTX)[0]
    rgba = _rgba8(normals, y)
    if alpha is not None:
        if fmt not in ("rgba8", "bc7"):
            raise NormalkitError(f"toksvig: {fmt} has no alpha channel for the variance; use rgba8 or bc7")
        rgba[..., 3] = np.round(np.clip(alpha, 0, 1) * 255).astype(np.uint8)
    if fmt == "rgba8":
        return rgba.tobytes()
    if fmt == "rg8":
        return np.ascontiguousarray(rgba[..., :2]).tobytes()
    etcpak = _lib("etcpak")
    p = np.ascontiguousarray(_padded(rgba))
    h, w = p.shape[:2]
    if fmt == "bc1":
        return etcpak.compress_bc1(p.tobytes(), w, h)
    return etcpak.compress_bc7(p.tobytes(), w, h, _bc7_params(quality))


def decode_level(data: bytes, width: int, height: int, fmt: str) -> NDArray:
    """The texels a GPU samples from ``data``: (H, W, 2) uint8 for bc5/rg8 (X, Y; the reader rebuilds Z),
    (H, W, 3) uint8 otherwise."""
    if fmt == "rgba8":
        return np.frombuffer(data, np.uint8, width * height * 4).reshape(height, width, 4)[..., :3].copy()
    if fmt == "rg8":
        return np.frombuffer(data, np.uint8, width * height * 2).reshape(height, width, 2).copy()
    texture2ddecoder = _lib("texture2ddecoder")
    pw, ph = width + (-width % 4), height + (-height % 4)
    need = (pw // 4) * (ph // 4) * BLOCK_BYTES[fmt]
    if len(data) < need:
        raise NormalkitError(f"{fmt}: {len(data)} bytes of blocks for {width}x{height}, expected {need}")
    decoder = {"bc5": texture2ddecoder.decode_bc5, "bc7": texture2ddecoder.decode_bc7,
               "bc1": texture2ddecoder.decode_bc1}[fmt]
    bgra = np.frombuffer(decoder(bytes(data[:need]), pw, ph), np.uint8).reshape(ph, pw, 4)[:height, :width]
    rgb = bgra[..., [2, 1, 0]]
    return np.ascontiguousarray(rgb[..., :2] if fmt == "bc5" else rgb)


_UNPACK = (np.arange(256, dtype=np.float32) * np.float32(2.0 / 255.0) - np.float32(1.0))


def texels_to_normals(texels: NDArray) -> NDArray:
    """Decoded 8-bit texels as the shader reads them: rgb * 2 - 1 normalised, or for two channels (x, y) with
    z = sqrt(1 - x² - y²) rebuilt, normalised."""
    v = _UNPACK[texels]  # a table: one pass, no float copy of the texels first
    return reconstruct_z(v) if v.shape[2] == 2 else renormalize(v)


def angular_error(reference: NDArray, decoded: NDArray) -> tuple[float, float, float]:
    """(mean, p99, max) in degrees between two maps of unit vectors.

    The angle is 2 asin(|a - b| / 2), which stays exact for small angles in float32 (the arccos of a dot product
    cannot resolve 0.02 degrees), and costs one pass: a 4096² map in about 0.3 s here."""
    a = np.asarray(reference, np.float32)
    b = np.asarray(decoded, np.float32)
    d = a - b
    half = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]) * np.float32(0.5)
    return degrees_summary(np.degrees(2.0 * np.arcsin(np.minimum(half, np.float32(1.0)))))


def degrees_summary(deg: NDArray) -> tuple[float, float, float]:
    """(mean, p99, max) of per-texel angles in degrees."""
    deg = np.asarray(deg).ravel()
    k = int(round(0.99 * (deg.size - 1)))
    p99 = float(kth_smallest(deg, k))
    return float(deg.mean(dtype=np.float64)), p99, float(deg.max())


def kth_smallest(values: NDArray, k: int) -> float:
    """The k-th smallest (from 0) of an array, as ``np.partition(values, k)[k]`` gives it, in linear time
    whatever the values: a large float32 array by a radix select on its bits (the 16 high bits counted, then the
    16 low bits of the values in the k-th's bin: native/kernels.cpp's ``bits_histogram``), other arrays by
    ``np.partition``. np.partition's introselect takes 2-3 s on a 4096² map of mostly equal angles (a flat
    map's); the radix select 0.05 s on any map (tests/test_compress.py checks both agree)."""
    v = np.ascontiguousarray(np.asarray(values).ravel())
    if not 0 <= k < v.size:
        raise NormalkitError(f"k: {k} is outside 0 .. {v.size - 1}")
    if v.dtype != np.float32 or v.size < 1 << 16:
        return np.partition(v, k)[k]
    from .._native import bits_histogram

    bits = v.view(np.uint32)
    # IEEE order as unsigned order: negatives reversed (all bits flipped), positives above them (sign bit set);
    # NaNs land above +inf, where np.partition puts them too
    counts = np.zeros(1 << 16, np.int64)
    bits_histogram(bits, -1, counts)
    cum = np.cumsum(counts)
    b = int(np.searchsorted(cum, k, side="right"))
    k -= int(cum[b - 1]) if b else 0
    counts[:] = 0
    bits_histogram(bits, b, counts)
    c = int(np.searchsorted(np.cumsum(counts), k, side="right"))
    found = np.uint32((b << 16) | c)
    raw = ~found if not found >> np.uint32(31) else found & np.uint32(0x7FFFFFFF)
    return np.array([raw], np.uint32).view(np.float32)[0]


def compress(normals: NDArray, fmt: str, *, mips: bool = False, quality: str = "normal", measure: str = "all",
             toksvig: bool = False, y: str = "opengl") -> tuple[list[EncodedLevel], list[LevelReport]]:
    """Encode a Y+ map (and its renormalised mip chain), stored in convention ``y``; report each level's angular
    error after decoding, read back as Y+ (``measure``: "all" levels, "first" only level 0, "none": errors reported
    as NaN). ``toksvig`` puts each level's Toksvig variance (docs/conventions.md: clip(sigma², 0, 1)) in the alpha
    channel (rgba8, bc7)."""
    from ..codec import flip_stored_green
    from ..conventions import GreenChannel, parse_green

    directx = parse_green(y) is GreenChannel.DIRECTX
    from .mips import mip_chain

    if toksvig and fmt not in ("rgba8", "bc7"):
        raise NormalkitError(f"toksvig: {fmt} has no alpha channel for the variance; use rgba8 or bc7")
    chain = mip_chain(normals, toksvig=toksvig) if mips or toksvig else None
    if chain is not None and not mips:
        chain = chain[:1]
    levels = [m.normals for m in chain] if chain is not None else [renormalize(np.asarray(normals, np.float32))]
    out, report = [], []
    for i, level in enumerate(levels):
        h, w = level.shape[:2]
        t = time.perf_counter()
        measured = measure == "all" or (measure == "first" and i == 0)
        angles = None
        if fmt == "bc5":  # the error measured in the encoder's own pass (its decoding tested equal to
            from ._bc5 import encode_bc5  # texture2ddecoder's in tests/test_compress.py)

            data, angles = encode_bc5(level, quality, directx=directx, measure=measured)
        else:
            data = encode_level(level, fmt, quality=quality, alpha=chain[i].variance if chain and toksvig else None,
                                y=y)
        seconds = time.perf_counter() - t
        if fmt == "bc5" and angles is not None:
            mean, p99, mx = degrees_summary(angles)
        elif measured:
            texels = decode_level(data, w, h, fmt)
            mean, p99, mx = angular_error(level, texels_to_normals(flip_stored_green(texels) if directx else texels))
        else:
            mean = p99 = mx = float("nan")
        out.append(EncodedLevel(w, h, data))
        report.append(LevelReport(i, w, h, round(mean, 4), round(p99, 4), round(mx, 4), BITS_PER_TEXEL[fmt],
                                  round(seconds, 4)))
    return out, report


def report_dict(report: list[LevelReport]) -> list[dict]:
    return [asdict(r) for r in report]
