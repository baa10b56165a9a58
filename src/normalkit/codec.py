"""Encoding and decoding of unit vectors as integer texels (docs/conventions.md).

``c = round((n * 0.5 + 0.5) * (2**bits - 1))`` with round-half-up, so a flat normal (0, 0, 1) is
(128, 128, 255) in 8 bits; decoding is ``n = normalize(c / (2**bits - 1) * 2 - 1)``. DirectX stores the green
texel as ``2**bits - 1 - c`` (flat: 127), an exact flip in the integer domain.
Normal maps are linear data: nothing here (or anywhere in normalkit) applies an sRGB curve to them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .conventions import GreenChannel, parse_green
from .errors import NormalkitError


def _check_vectors(n: NDArray, name: str = "normals", channels: tuple[int, ...] = (3,)) -> None:
    n = n if isinstance(n, np.ndarray) else np.asarray(n)
    if n.ndim != 3 or n.shape[2] not in channels or not np.issubdtype(n.dtype, np.number):
        want = " or ".join(f"(H, W, {c})" for c in channels)
        raise NormalkitError(f"{name}: expected numbers of shape {want}, got {n.shape} {n.dtype}")


def encode(normals: NDArray, *, bits: int = 8, dither: bool = False, seed: int = 0,
           y: str = "opengl") -> NDArray:
    """Quantise unit vectors in [-1, 1] to unsigned integers.

    Parameters
    ----------
    normals : (H, W, C) float32
        Components in [-1, 1] (values outside are clipped).
    bits : {8, 16}
        Output depth: uint8 or uint16.
    dither : bool
        Add triangular (TPDF) noise of one step before rounding, which trades banding for grain.
    seed : int
        Seed of the dither noise (a hash of seed and texel position: reproducible, any size).
    y : {'opengl', 'directx'}
        The convention stored. ``normals`` are Y+ (normalkit's own); DirectX's green is the OpenGL texel
        flipped in the integer domain, ``2^bits - 1 - c`` (docs/conventions.md), so the flip is exact both ways.

    Returns
    -------
    (H, W, C) uint8 or uint16

    Examples
    --------
    >>> import numpy as np
    >>> flat = np.array([[[0.0, 0.0, 1.0]]], np.float32)
    >>> encode(flat).tolist(), encode(flat, y="directx").tolist(), encode(flat, bits=16).tolist()
    ([[[128, 128, 255]]], [[[128, 127, 255]]], [[[32768, 32768, 65535]]])
    """
    if bits not in (8, 16):
        raise NormalkitError(f"bits: expected 8 or 16, got {bits!r}")
    normals = np.ascontiguousarray(normals, dtype=np.float32)
    if normals.ndim != 3:
        raise NormalkitError(f"normals: expected shape (H, W, C), got {normals.shape}")
    from ._native import encode as encode_kernel  # native/kernels.cpp

    out = np.empty(normals.shape, dtype=np.uint8 if bits == 8 else np.uint16)
    flip = 1 if parse_green(y) is GreenChannel.DIRECTX and normals.shape[2] > 1 else -1
    encode_kernel(normals, float(2**bits - 1), _dither_seed(dither, seed), flip, out)
    return out


def flip_stored_green(texels: NDArray) -> NDArray:
    """Texels of one convention as the other stores them: ``max - g`` for integers (exact), ``-g`` for floats;
    a new array. Readers and writers apply it at the edge: inside normalkit every map is Y+."""
    t = np.array(texels, copy=True)
    if t.dtype in (np.uint8, np.uint16):
        t[..., 1] = np.iinfo(t.dtype).max - t[..., 1]
    else:
        t[..., 1] = -t[..., 1]
    return t


def _dither_seed(dither: bool, seed: int) -> int:
    if seed < 0:
        raise NormalkitError(f"seed: expected a non-negative integer, got {seed}")
    return int(seed) if dither else -1


def decode(texels: NDArray, *, normalize: bool = True) -> NDArray:
    """Turn integer (or float [0, 1]) texels back into vectors in [-1, 1].

    Parameters
    ----------
    texels : (H, W, 2|3|4) uint8, uint16, or float in [0, 1]
        Two channels mean X and Y only: Z is reconstructed. A fourth channel (alpha) is dropped.
    normalize : bool
        Rescale each vector to unit length (what a shader does). ``False`` keeps the raw lengths,
        which :func:`normalkit.maps.check_map` uses to measure how far from unit the data is.

    Returns
    -------
    (H, W, 3) float32

    Examples
    --------
    >>> import numpy as np
    >>> [round(float(v), 4) for v in decode(np.array([[[255, 128, 128]]], np.uint8), normalize=False)[0, 0]]
    [1.0, 0.0039, 0.0039]
    >>> [round(float(v), 4) for v in decode(np.array([[[128, 128]]], np.uint8))[0, 0]]  # two channels: z rebuilt
    [0.0039, 0.0039, 1.0]
    """
    _check_vectors(texels, "texels", (2, 3, 4))
    if texels.dtype == np.uint8:
        scale = 1.0 / 255.0
    elif texels.dtype == np.uint16:
        scale = 1.0 / 65535.0
    elif np.issubdtype(texels.dtype, np.floating):
        scale = 1.0
    else:
        raise NormalkitError(f"texels: expected uint8, uint16 or float, got {texels.dtype}")
    v = texels[..., :3].astype(np.float32) * np.float32(2.0 * scale) - np.float32(1.0)
    if v.shape[2] == 2:
        return reconstruct_z(v)
    return renormalize(v) if normalize else v


def renormalize(normals: NDArray) -> NDArray:
    """Scale every vector to unit length; zero vectors become (0, 0, 1).

    normals : (H, W, 3) float -> (H, W, 3) float32
    """
    _check_vectors(normals)
    n = np.asarray(normals, dtype=np.float32)
    if n.size >= 3 << 16 and n.flags.c_contiguous:  # large maps: one compiled pass, the same bits (tested)
        from ._native import renormalize as renormalize_kernel  # native/kernels.cpp

        out = np.empty_like(n)
        renormalize_kernel(n, out)
        return out
    # elementwise in a fixed order (not einsum or BLAS), so every CPU gives the same bits
    with np.errstate(over="ignore"):
        length = np.sqrt(n[..., 0] * n[..., 0] + n[..., 1] * n[..., 1] + n[..., 2] * n[..., 2])
    huge = ~np.isfinite(length)  # components near float32's limit: their squares overflow
    if huge.any():
        length[huge] = np.linalg.norm(n[huge].astype(np.float64), axis=-1)
    ok = length > 1e-12
    if ok.all():  # the usual case: one division, no masks
        return n / length[..., None]
    out = np.empty_like(n)
    np.divide(n, length[..., None], out=out, where=ok[..., None])
    out[~ok] = (0.0, 0.0, 1.0)
    return out


def reconstruct_z(xy: NDArray) -> NDArray:
    """Rebuild Z >= 0 from the X and Y of unit vectors (two-channel maps such as BC5/RG).

    xy : (H, W, 2) or (H, W, 3) float in [-1, 1] (a third channel is ignored) -> (H, W, 3) float32
    """
    _check_vectors(xy, "xy", (2, 3))
    x = np.asarray(xy[..., 0], np.float32)
    y = np.asarray(xy[..., 1], np.float32)
    z = np.sqrt(np.clip(1.0 - x * x - y * y, 0.0, None))
    return renormalize(np.stack([x, y, z], axis=-1))
