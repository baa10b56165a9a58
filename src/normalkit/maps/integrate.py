"""Height from a normal map: Frankot-Chellappa least-squares integration in the Fourier domain.

The derivative used is the spectrum of the central difference, i sin(w), so a map made by
``normals_from_height(h, kernel='central', edges='wrap')`` integrates back to h exactly (up to a
constant and the Nyquist components that the central difference cannot see).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..codec import _check_vectors
from ..errors import NormalkitError


@dataclass
class HeightResult:
    """The integrated height and how well its gradient explains the map."""

    height: NDArray  #: (H, W) float32, in texel units of strength 1, mean 0
    error_deg: float  #: mean angle between the map and normals rebuilt from ``height``


def gradient_from_normals(normals: NDArray, *, min_z: float = 1e-3) -> tuple[NDArray, NDArray]:
    """(∂h/∂x, ∂h/∂row) per texel for strength 1, from Y+ normals: p = -nx/nz, q = ny/nz."""
    _check_vectors(normals)
    n = np.asarray(normals, np.float32)
    z = np.maximum(n[..., 2], min_z)
    return -n[..., 0] / z, n[..., 1] / z


def height_from_normals(normals: NDArray, *, edges: str = "wrap") -> HeightResult:
    """Integrate a Y+ normal map into a height field.

    Parameters
    ----------
    normals : (H, W, 3) float, Y+
    edges : {'wrap', 'mirror'}
        'wrap' for tileable maps; 'mirror' integrates the map's mirrored 2x extension, which avoids
        the wrap-around artefacts of a map whose opposite edges do not meet.

    Returns
    -------
    HeightResult with height (H, W) float32 (strength-1 texel units, mean 0) and the mean round-trip
    angle in degrees.
    """
    if edges not in ("wrap", "mirror"):
        raise NormalkitError(f"edges: expected 'wrap' or 'mirror', got {edges!r}")
    p, q = gradient_from_normals(normals)
    rows, cols = p.shape
    if edges == "mirror":  # even extension of h: p is odd across vertical edges, q across horizontal
        p = np.block([[p, -p[:, ::-1]], [p[::-1, :], -p[::-1, ::-1]]])
        q = np.block([[q, q[:, ::-1]], [-q[::-1, :], -q[::-1, ::-1]]])
    wx = 2 * np.pi * np.fft.fftfreq(p.shape[1])[None, :]
    wy = 2 * np.pi * np.fft.fftfreq(p.shape[0])[:, None]
    dx, dy = 1j * np.sin(wx), 1j * np.sin(wy)
    denom = np.abs(dx) ** 2 + np.abs(dy) ** 2
    num = np.conj(dx) * np.fft.fft2(p) + np.conj(dy) * np.fft.fft2(q)
    spectrum = np.divide(num, denom, out=np.zeros_like(num), where=denom > 1e-12)
    h = np.real(np.fft.ifft2(spectrum))[:rows, :cols].astype(np.float32)
    h -= h.mean()
    return HeightResult(height=h, error_deg=_round_trip_error(normals, h, edges))


def _round_trip_error(normals: NDArray, h: NDArray, edges: str) -> float:
    from ..generate import normals_from_height

    rebuilt = normals_from_height(h, strength=1.0, kernel="central", edges="wrap" if edges == "wrap" else "clamp")
    n = np.asarray(normals, np.float32)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    cos = np.clip(np.einsum("...i,...i->...", n, rebuilt), -1.0, 1.0)
    return float(np.degrees(np.arccos(cos)).mean())


def normalize_height(h: NDArray) -> tuple[NDArray, float]:
    """Map a height to [0, 1]; returns it and the strength that reproduces the original slopes."""
    lo, hi = float(h.min()), float(h.max())
    span = hi - lo
    if span <= 0:
        return np.full_like(h, 0.5, dtype=np.float32), 0.0
    return ((h - lo) / span).astype(np.float32), span
