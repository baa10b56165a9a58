"""Height fields from colour or grey images (what "Generate Normal Map" filters start from)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from .options import DEFAULTS, GenerateOptions

#: The ways a height can be taken from an image's channels.
_LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)  # Rec. 709 weights, on the stored values


def to_unit_float(image: NDArray, *, name: str = "image") -> NDArray:
    """uint8 / uint16 -> float32 in [0, 1]; float input is returned as float32 unchanged."""
    a = np.asarray(image)
    if a.dtype == np.uint8:
        return a.astype(np.float32) * np.float32(1 / 255)
    if a.dtype == np.uint16:
        return a.astype(np.float32) * np.float32(1 / 65535)
    if np.issubdtype(a.dtype, np.floating):
        return a.astype(np.float32, copy=False)
    raise NormalkitError(f"{name}: expected uint8, uint16 or float pixels, got {a.dtype}")


def height_from_image(
    image: NDArray,
    *,
    source: str = DEFAULTS.source,
    invert: bool = False,
    blur: float = DEFAULTS.blur,
    dequantize: bool = False,
    edges: str = DEFAULTS.edges,
) -> NDArray:
    """Turn an image into a height field.

    Parameters
    ----------
    image : (H, W) or (H, W, C) uint8, uint16 or float
        Grey, grey+alpha, RGB or RGBA pixels, row 0 at the top.
    source : {'luminance', 'average', 'max', 'min', 'r', 'g', 'b', 'alpha'}
        How channels become one height. Grey images ignore it (except 'alpha').
    invert : bool
        Use 1 - h (dark is high).
    blur : float
        Gaussian pre-blur sigma in texels (0: none).
    dequantize : bool
        Remove the terraces of 8-bit heights: smooth, but never leave the half-step interval that
        each stored value stands for.
    edges : {'wrap', 'clamp'}
        Boundary rule for the blur and dequantisation.

    Returns
    -------
    (H, W) float32 in [0, 1]
    """
    a = np.asarray(image)
    if a.ndim not in (2, 3):
        raise NormalkitError(f"image: expected shape (H, W) or (H, W, C), got {a.shape}")
    source, invert, blur, dequantize, edges = GenerateOptions.checked(source=source, invert=invert, blur=blur,
                                                                      dequantize=dequantize, edges=edges)
    step = {np.dtype(np.uint8): 1 / 255, np.dtype(np.uint16): 1 / 65535}.get(a.dtype, 0.0)
    channels = 1 if a.ndim == 2 else a.shape[2]
    if source == "alpha" and channels not in (2, 4):
        raise NormalkitError(f"source: 'alpha' needs an image with alpha, this one has {channels} channel(s)")
    h = _by_rows(a, lambda f: _combine(f, source, channels))
    if dequantize and step and channels <= 2:
        h = dequantize_height(h, step=step, edges=edges)
    if not (np.isfinite(blur) and 0 <= blur <= max(h.shape)):  # a wider blur only costs time: bounded by the image
        raise NormalkitError(f"blur: expected a sigma from 0 to {max(h.shape)} texels (the image's size), got {blur}")
    if blur > 0:
        from scipy.ndimage import gaussian_filter

        h = gaussian_filter(h, blur, mode="wrap" if edges == "wrap" else "reflect").astype(np.float32)
    if invert:
        h = 1.0 - h
    return h


def _combine(f: NDArray, source: str, channels: int) -> NDArray:
    """One height from float channels (..., C) in [0, 1]."""
    if f.ndim == 2:
        return f
    if source == "alpha":
        return f[..., -1]
    if channels <= 2:
        return f[..., 0]
    if source == "luminance":  # elementwise, not `rgb @ _LUMA`: BLAS kernels differ between CPUs
        return f[..., 0] * _LUMA[0] + f[..., 1] * _LUMA[1] + f[..., 2] * _LUMA[2]
    rgb = f[..., :3]
    if source == "average":
        return rgb.mean(axis=-1)
    if source == "max":
        return rgb.max(axis=-1)
    if source == "min":
        return rgb.min(axis=-1)
    return rgb[..., "rgb".index(source)]


def _by_rows(a: NDArray, combine, rows: int = 256) -> NDArray:
    """(H, W) float32 from ``combine(to_unit_float(block))`` over blocks of rows: a 16384² RGB image never
    has a float copy of all its channels (3.2 GB), only of one block."""
    out = np.empty(a.shape[:2], np.float32)
    for r0 in range(0, a.shape[0], rows):
        out[r0:r0 + rows] = combine(to_unit_float(a[r0:r0 + rows]))
    return out


def dequantize_height(h: NDArray, *, step: float, edges: str = "wrap", iterations: int = 8) -> NDArray:
    """Smooth the staircase of quantised heights while staying within +-step/2 of every stored value.

    Alternating projections: blur (sigma 1.5 texels), then clip back to the quantisation interval.
    A ramp that 8 bits turned into terraces comes back as a ramp; real edges stay where they were.
    """
    from scipy.ndimage import gaussian_filter

    lo, hi = h - step / 2, h + step / 2
    g = h.copy()
    mode = "wrap" if edges == "wrap" else "reflect"
    for _ in range(iterations):
        g = np.clip(gaussian_filter(g, 1.5, mode=mode), lo, hi)
    return g.astype(np.float32)
