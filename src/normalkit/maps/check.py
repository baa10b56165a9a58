"""Checks of a normal map: unit length, back-facing texels, seams, and the green convention.

Convention detection (docs/conventions.md): a map made from a height field is the gradient of a function, so
the curl of its slope field (p, q) = (-nx/nz, -ny/nz) vanishes. Read with the wrong green sign, q
changes sign and the curl becomes about as large as the gradient's mixed derivatives. Comparing the
two curl energies tells Y+ from Y-; it cannot see an inverted height (that flips both p and q).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from ..codec import _check_vectors


@dataclass
class MapReport:
    convention: str  #: "opengl", "directx" or "unknown"
    confidence: float  #: 0 (no idea) .. 1 (certain)
    unit_length: dict[str, float]  #: mean, min, max of |n| before renormalising
    z_nonpositive_fraction: float  #: share of texels with n.z <= 0 (pointing into the surface)
    tileable: float  #: seam jump / interior jump; about 1 for a seamless tile, large otherwise
    seamless: bool  #: tileable < 2
    valid: bool  #: unit length within 3 % and no texel with n.z <= 0

    def to_dict(self) -> dict:
        return asdict(self)


def _curl_energy(p: NDArray, q: NDArray, sign: float) -> float:
    """Mean squared curl of (p, sign*q), p = dh/dx, q = -dh/drow... on the interior, central differences."""
    dp_drow = 0.5 * (p[2:, 1:-1] - p[:-2, 1:-1])
    dq_dx = 0.5 * (q[1:-1, 2:] - q[1:-1, :-2])
    c = dp_drow - sign * dq_dx
    return float(np.mean(c.astype(np.float64) ** 2))


def detect_convention(normals: NDArray) -> tuple[str, float]:
    """Guess the green convention of a map read as Y+ (no flip applied). Returns (name, confidence).

    With p = -nx/nz = dh/dx and r = ny/nz (= dh/drow for a Y+ map, -dh/drow for Y-), the curl
    dp/drow - dr/dx is zero for a Y+ map and dp/drow + dr/dx is zero for a Y- map.
    """
    _check_vectors(normals)
    n = np.asarray(normals, np.float32)
    if n.shape[0] < 3 or n.shape[1] < 3:
        return "unknown", 0.0
    z = np.maximum(n[..., 2], 0.05)
    p, r = -n[..., 0] / z, n[..., 1] / z
    e_gl = _curl_energy(p, r, 1.0)
    e_dx = _curl_energy(p, r, -1.0)
    big, small = max(e_gl, e_dx), min(e_gl, e_dx)
    if big <= 1e-12:  # no mixed derivatives at all (flat map, or slopes along one axis only)
        return "unknown", 0.0
    confidence = 1.0 - small / big
    if confidence < 0.3:
        return "unknown", confidence
    return ("opengl" if e_gl < e_dx else "directx"), confidence


def seam_ratio(normals: NDArray) -> float:
    """How much larger the jump across the wrap-around edges is than between interior neighbours."""
    n = np.asarray(normals, np.float32)
    if min(n.shape[:2]) < 2:  # no interior neighbours on some axis: nothing to compare the seam with
        return float("nan")
    inner = np.concatenate([np.abs(np.diff(n, axis=1)).ravel(), np.abs(np.diff(n, axis=0)).ravel()])
    seam = np.concatenate([np.abs(n[:, 0] - n[:, -1]).ravel(), np.abs(n[0, :] - n[-1, :]).ravel()])
    ref = float(np.mean(inner))
    if ref <= 1e-9:
        return 1.0 if float(np.mean(seam)) <= 1e-6 else float("inf")
    return float(np.mean(seam)) / ref


def check_map(raw: NDArray) -> MapReport:
    """Measure a normal map as read, *before* renormalising: (H, W, 3) float in [-1, 1], Y+."""
    _check_vectors(raw)
    n = np.asarray(raw, np.float32)
    length = np.linalg.norm(n.astype(np.float64), axis=-1)  # float64: values near 1e38 do not overflow
    unit = {"mean": float(length.mean()), "min": float(length.min()), "max": float(length.max())}
    z_bad = float(np.mean(n[..., 2] <= 0))
    convention, confidence = detect_convention(n)
    tile = seam_ratio(n)
    valid = unit["min"] > 0.97 and unit["max"] < 1.03 and z_bad == 0.0
    return MapReport(convention, round(confidence, 4), unit, z_bad, tile, bool(tile < 2.0), bool(valid))
