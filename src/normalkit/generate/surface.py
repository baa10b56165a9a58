"""Maps of the same relief beside the normal map: ambient occlusion, curvature and roughness of the height field.

The relief is the one the normal map shows: heights in texel units, ``H = strength * h`` with ``h`` the height
in [0, 1] (the normals are ``(-dH/dx, -dH/dy, 1)`` normalised, derivatives per texel), over a flat base surface
(the mesh's). Both maps are functions of ``H`` alone, so they agree with the normal map by construction.

Ambient occlusion (horizon-based)
    For ``directions`` azimuths ``phi`` the horizon of texel p is the steepest rise ``m(phi) = max(0, max_s
    (H(p + s d) - H(p)) / s)`` over steps ``s = 1 .. radius`` texels (bilinear samples). The sky above the base
    surface, cosine-weighted about its normal, is visible above elevation ``atan m`` with weight
    ``cos^2(atan m) = 1 / (1 + m^2)`` (integrate ``sin e cos e`` from the horizon to the zenith), so
    ``AO = mean over phi of 1 / (1 + m^2)``: 1 on flat ground, 1/2 at the foot of an infinite wall. The
    closed form for a wall of height W at distance d is in tests/test_surface_maps.py.

Curvature (convexity)
    Mean curvature of the surface ``z = H(x, y)``, sign flipped so that bumps are positive:
    ``c = -((1 + Hy^2) Hxx - 2 Hx Hy Hxy + (1 + Hx^2) Hyy) / (2 (1 + Hx^2 + Hy^2)^1.5)`` in 1/texel, by
    central differences, of the relief smoothed by a Gaussian (``blur``, 1 texel: 8-bit terraces). A sphere cap
    of radius r has c = 1/r everywhere (a cylinder 1/(2r)). Written as
    ``c * radius``: a feature of radius ``radius`` texels is +1 (white in an integer file, where
    0.5 + 0.5 * clip(c * radius, -1, 1) is stored: mid-grey is flat), a float file keeps it unclipped.

Roughness (an estimate from the relief)
    How rough the surface looks where its relief varies within ``radius`` texels, as Toksvig (2005) reads a
    filtered normal map: the unit normals ``n = (-Hx, -Hy, 1) / |.|`` (central differences) averaged over a
    Gaussian window of sigma ``radius``, ``r = |mean n|``; the spread of the normals is ``s2 = (1 - r) / r``,
    and a GGX/Beckmann lobe whose slopes vary by ``alpha^2 / 2`` per axis takes it on as
    ``alpha^2 = base^4 + 2 s2`` (the same sum as Tokuyoshi & Kaplanyan's specular anti-aliasing). Written as
    glTF's perceptual roughness ``sqrt(alpha)``, clipped to 1: flat or evenly sloped ground is ``base``, a
    patch of fine relief rougher. The closed form for a tent-shaped relief is in tests/test_surface_maps.py.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from .options import AO_DIRECTIONS, AO_RADIUS, CURVATURE_BLUR_MAX, ROUGHNESS_RADIUS_MAX


def ambient_occlusion(height: NDArray, *, strength: float, radius: int = 16, directions: int = 16,
                      edges: str = "wrap") -> NDArray:
    """Horizon-based ambient occlusion of the relief ``strength * height`` (height in [0, 1]; module doc):
    float32 in [0, 1], 1 where the whole sky above the base surface is seen."""
    (r0, r1), (d0, d1) = AO_RADIUS, AO_DIRECTIONS
    if not (isinstance(radius, (int, np.integer)) and r0 <= radius <= r1):
        raise NormalkitError(f"ao_radius: expected a whole number of texels from {r0} to {r1}, got {radius!r}",
                             option="ao_radius")
    if not (isinstance(directions, (int, np.integer)) and d0 <= directions <= d1):
        raise NormalkitError(f"ao_directions: expected a whole number from {d0} to {d1}, got {directions!r}",
                             option="ao_directions")
    h = np.ascontiguousarray(np.asarray(height, np.float64) * float(strength))
    phi = (np.arange(directions) + 0.5) * (2 * np.pi / directions)  # no direction along an axis
    out = np.empty(h.shape, np.float64)
    from .._native import ambient_occlusion as ao_kernel  # native/kernels.cpp (twin: tests/twins/surface.py)

    ao_kernel(h, np.cos(phi), np.sin(phi), int(radius), edges == "wrap", out)
    return out.astype(np.float32)


def _diff(h: NDArray, axis: int, wrap: bool) -> tuple[NDArray, NDArray]:
    """First and second central differences along an axis (one-sided by point reflection at a clamped edge,
    as the normal kernels extend the height: h[-k] = 2 h[0] - h[k])."""
    if wrap:
        ahead, behind = np.roll(h, -1, axis), np.roll(h, 1, axis)
    else:
        pad = [(0, 0), (0, 0)]
        pad[axis] = (1, 1)
        p = np.pad(h, pad, mode="reflect", reflect_type="odd")
        sl = [slice(None), slice(None)]
        sl[axis] = slice(2, None)
        ahead = p[tuple(sl)]
        sl[axis] = slice(None, -2)
        behind = p[tuple(sl)]
    return (ahead - behind) / 2, ahead - 2 * h + behind


def convexity(height: NDArray, *, strength: float, edges: str = "wrap") -> NDArray:
    """Signed mean curvature (bumps positive) of the relief ``strength * height``, in 1/texel (module doc)."""
    wrap = edges == "wrap"
    h = np.asarray(height, np.float64) * float(strength)
    hx, hxx = _diff(h, 1, wrap)
    hy, hyy = _diff(h, 0, wrap)
    hxy, _ = _diff(hx, 0, wrap)
    g = 1.0 + hx * hx + hy * hy
    c = -((1.0 + hy * hy) * hxx - 2.0 * hx * hy * hxy + (1.0 + hx * hx) * hyy) / (2.0 * g ** 1.5)
    return c.astype(np.float32)


def curvature_map(height: NDArray, *, strength: float, radius: float, blur: float = 1.0,
                  edges: str = "wrap") -> NDArray:
    """``convexity * radius``: +1 for a bump of radius ``radius`` texels, 0 flat, negative in hollows. The
    relief is smoothed first by a Gaussian of sigma ``blur`` texels: second differences of an 8-bit height are
    its terraces (one step at strength 8 is a curvature of 0.03 per texel), which sigma 1 removes while a
    bump of radius 8 keeps its curvature within 1 %."""
    if not (math.isfinite(radius) and radius > 0):
        raise NormalkitError(f"curvature_radius: expected a positive number of texels, got {radius!r}",
                             option="curvature_radius")
    if not (math.isfinite(blur) and 0 <= blur <= CURVATURE_BLUR_MAX):
        raise NormalkitError(f"curvature_blur: expected a sigma from 0 to {CURVATURE_BLUR_MAX:g} texels, got {blur!r}",
                             option="curvature_blur")
    h = np.asarray(height, np.float64)
    if blur > 0:
        from scipy.ndimage import gaussian_filter

        h = gaussian_filter(h, blur, mode="wrap" if edges == "wrap" else "reflect")
    return (convexity(h, strength=strength, edges=edges) * np.float32(radius)).astype(np.float32)


def roughness_map(height: NDArray, *, strength: float, radius: float, base: float, edges: str = "wrap") -> NDArray:
    """Perceptual roughness of the relief ``strength * height`` seen over a Gaussian window of sigma ``radius``
    texels, over a surface of roughness ``base`` (module doc), in [0, 1]."""
    if not (math.isfinite(radius) and 0 < radius <= ROUGHNESS_RADIUS_MAX):
        raise NormalkitError(f"roughness_radius: expected a sigma in (0, {ROUGHNESS_RADIUS_MAX:g}] texels, got "
                             f"{radius!r}", option="roughness_radius")
    if not (math.isfinite(base) and 0 <= base <= 1):
        raise NormalkitError(f"roughness_base: expected a roughness in [0, 1], got {base!r}", option="roughness_base")
    from scipy.ndimage import gaussian_filter

    wrap = edges == "wrap"
    h = np.asarray(height, np.float64) * float(strength)
    hx, _ = _diff(h, 1, wrap)
    hy, _ = _diff(h, 0, wrap)
    inv = 1.0 / np.sqrt(1.0 + hx * hx + hy * hy)
    mode = "wrap" if wrap else "reflect"
    mean = [gaussian_filter(c, radius, mode=mode) for c in (-hx * inv, -hy * inv, inv)]
    r = np.clip(np.sqrt(mean[0] ** 2 + mean[1] ** 2 + mean[2] ** 2), 1e-6, 1.0)
    alpha2 = float(base) ** 4 + 2.0 * (1.0 - r) / r
    return np.clip(alpha2 ** 0.25, 0.0, 1.0).astype(np.float32)
