"""Lighting equations in NumPy: the same ones the GLSL renderer uses, for previews and tests.

Colours: albedo textures are sRGB; lighting happens in linear space; output is sRGB.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def srgb_to_linear(c: NDArray) -> NDArray:
    c = np.asarray(c, np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(c: NDArray) -> NDArray:
    c = np.clip(np.asarray(c, np.float32), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055).astype(np.float32)


def blinn_phong(normals: NDArray, albedo_linear: NDArray, light_dir: NDArray, view_dir: NDArray, *,
                ambient: float = 0.08, specular: float = 0.25, shininess: float = 48.0) -> NDArray:
    """Ambient + Lambert + Blinn-Phong for one directional light (``light_dir`` points to the light).

    normals (..., 3) unit, albedo (..., 3) linear; returns linear radiance (..., 3) float32.
    """
    ld = np.asarray(light_dir, np.float32)
    ld = ld / np.linalg.norm(ld)
    vd = np.asarray(view_dir, np.float32)
    vd = vd / np.linalg.norm(vd)
    half = (ld + vd) / np.linalg.norm(ld + vd)
    ndl = np.clip(normals @ ld, 0.0, None)[..., None]
    ndh = np.clip(normals @ half, 0.0, None)[..., None]
    spec = specular * ndh**shininess * (ndl > 0)
    return (albedo_linear * (ambient + ndl) + spec).astype(np.float32)


def shade_plane(normals: NDArray, albedo_srgb: NDArray, light_dir: NDArray) -> NDArray:
    """A normal-mapped plane facing the viewer (tangent space = world space): uint8 sRGB (H, W, 3)."""
    lit = blinn_phong(normals, srgb_to_linear(albedo_srgb), light_dir, np.array([0.0, 0.0, 1.0]))
    return np.round(linear_to_srgb(lit) * 255).astype(np.uint8)
