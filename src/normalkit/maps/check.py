"""Checks of a normal map: unit length, back-facing texels, seams, and the green convention.

Convention detection (docs/conventions.md): a map made from a height field is the gradient of a function, so
the curl of its slope field (p, q) = (-nx/nz, -ny/nz) vanishes. Read with the wrong green sign, q
changes sign and the curl becomes about as large as the gradient's mixed derivatives. Comparing the
two curl energies tells Y+ from Y-; it cannot see an inverted height (that flips both p and q).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..codec import _check_vectors
from ..tiling import NOT_TILING, seam_ratio  # the one seam rule, with generate's note

#: Rows of a map measured at a time: memory for ``check`` stays a few strips of floats whatever the map's size
STRIP = 512
#: The scales (box-averaged texel blocks) at which the convention is measured: 8-bit rounding and block compression
#: (BC5 quantises each 4x4 block to 8 levels per channel) add curl noise at the texel scale that block means no
#: longer have, so a smooth map that reads 0.71 at the texel scale reads 0.99 on its 8x8 means
SCALES = (1, 2, 4, 8)


@dataclass
class MapReport:
    convention: str  #: "opengl", "directx" or "unknown"
    confidence: float  #: 0 (no idea) .. 1 (certain)
    unit_length: dict[str, float]  #: mean, min, max of |n| before renormalising
    z_nonpositive_fraction: float  #: share of texels with n.z <= 0 (pointing into the surface)
    tileable: float  #: seam jump / interior jump (seam_ratio); about 1 for a seamless tile, large otherwise
    seamless: bool  #: tileable <= NOT_TILING
    valid: bool  #: unit length within 3 % and no texel with n.z <= 0 (z = 0 rebuilt from two channels aside)
    z_zero_rebuilt: float = 0.0  #: share of texels of a two-channel map (BC5) with x² + y² >= 1, rebuilt as z = 0

    def to_dict(self) -> dict:
        return asdict(self)


class _Rows(Protocol):
    shape: tuple[int, ...]

    def rows(self, a: int = 0, b: int | None = None) -> NDArray: ...


class _ArrayRows:
    def __init__(self, n: NDArray):
        _check_vectors(n)
        self._n, self.shape = n, n.shape

    def rows(self, a: int = 0, b: int | None = None) -> NDArray:
        return np.asarray(self._n[a:b], np.float32)


def _curl_sums(n: NDArray) -> tuple[float, float, int]:
    """Sums of the squared curl of the slopes of ``n`` read as Y+ and as Y-, on its interior, and their count.
    With p = -nx/nz = dh/dx and r = ny/nz (= dh/drow for a Y+ map, -dh/drow for Y-), the curl dp/drow - dr/dx is
    zero for a Y+ map and dp/drow + dr/dx is zero for a Y- map."""
    if n.shape[0] < 3 or n.shape[1] < 3:
        return 0.0, 0.0, 0
    z = np.maximum(n[..., 2], 0.05)
    p, r = -n[..., 0] / z, n[..., 1] / z
    dp_drow = (0.5 * (p[2:, 1:-1] - p[:-2, 1:-1])).astype(np.float64)
    dr_dx = (0.5 * (r[1:-1, 2:] - r[1:-1, :-2])).astype(np.float64)
    return float(np.sum((dp_drow - dr_dx) ** 2)), float(np.sum((dp_drow + dr_dx) ** 2)), dp_drow.size


def _box(n: NDArray, s: int) -> NDArray:
    """Means of s x s blocks (the rows and columns that do not fill a block dropped)."""
    if s == 1:
        return n
    h, w = n.shape[0] // s * s, n.shape[1] // s * s
    return n[:h, :w].reshape(h // s, s, w // s, s, 3).mean(axis=(1, 3), dtype=np.float32)


def _verdict(e_gl: float, e_dx: float) -> tuple[str, float]:
    big, small = max(e_gl, e_dx), min(e_gl, e_dx)
    if big <= 1e-12:  # no mixed derivatives at all (flat map, or slopes along one axis only)
        return "unknown", 0.0
    confidence = 1.0 - small / big
    if confidence < 0.3:
        return "unknown", confidence
    return ("opengl" if e_gl < e_dx else "directx"), confidence


def _strips(h: int) -> list[tuple[int, int]]:
    return [(a, min(a + STRIP, h)) for a in range(0, h, STRIP)]


def _convention(src: _Rows) -> tuple[str, float]:
    """The curl energies at each of SCALES, summed strip by strip (each strip read with one block row of halo on
    either side); the verdict of the scale that tells the two readings apart best."""
    h = src.shape[0]
    best = ("unknown", 0.0)
    for s in SCALES:
        hs = h // s
        if hs < 3 or src.shape[1] // s < 3:
            continue
        gl = dx = 0.0
        for a, b in _strips(hs):  # rows a..b of the s-scaled map; the curl of rows a..b needs a - 1 and b
            lo, hi = max(a - 1, 0), min(b + 1, hs)
            e = _curl_sums(_box(src.rows(lo * s, hi * s), s))
            gl, dx = gl + e[0], dx + e[1]
        found = _verdict(gl, dx)
        if found[1] > best[1]:
            best = found
    return best


def detect_convention(normals: NDArray) -> tuple[str, float]:
    """Guess the green convention of a map read as Y+ (no flip applied). Returns (name, confidence).

    The curl of a height field's slopes vanishes; read with the wrong green sign it is about as large as the
    mixed derivatives. Measured on the texels and on their 2x2, 4x4 and 8x8 means (block compression's noise lives at
    the texel scale), the most telling scale decides.
    """
    return _convention(_ArrayRows(np.asarray(normals)))


def check_map(raw: NDArray | _Rows, *, stored: NDArray | None = None) -> MapReport:
    """Measure a normal map as read, *before* renormalising: (H, W, 3) float in [-1, 1], Y+, or a row source
    (:class:`normalkit.io.NormalRows`) read strip by strip, so a 16k map costs strips, not copies of itself.
    ``stored``: the texels as the file holds them, for the seam rule (default: the vectors)."""
    src = raw if hasattr(raw, "rows") else _ArrayRows(np.asarray(raw))
    two = stored is not None and stored.ndim == 3 and stored.shape[2] == 2
    h, w = src.shape[:2]
    total = 0.0
    lo, hi = float("inf"), 0.0
    z_bad = z_zero = 0
    for a, b in _strips(h):
        n = src.rows(a, b)
        length = np.linalg.norm(n.astype(np.float64), axis=-1)  # float64: values near 1e38 do not overflow
        total += float(length.sum())
        lo, hi = min(lo, float(length.min())), max(hi, float(length.max()))
        bad = n[..., 2] <= 0
        if two:  # x² + y² >= 1 rebuilt as z = 0: what the encoder's rounding gives at grazing texels, not a fault
            zero = bad & (n[..., 2] == 0)
            z_zero += int(zero.sum())
            bad &= ~zero
        z_bad += int(bad.sum())
        del n, length, bad
    count = max(h * w, 1)
    unit = {"mean": total / count, "min": lo if h * w else 0.0, "max": hi}
    convention, confidence = _convention(src)
    tile = seam_ratio(stored if stored is not None else src.rows())
    z_frac = z_bad / count
    valid = unit["min"] > 0.97 and unit["max"] < 1.03 and z_frac == 0.0
    return MapReport(convention, round(confidence, 4), unit, z_frac, tile, bool(tile <= NOT_TILING), bool(valid),
                     z_zero / count)
