"""Normals from a height field: derivative kernels, strength, edges, multi-scale detail, min-z.

Strength ``k`` means n ∝ (-k ∂h/∂x, -k ∂h/∂y_up, 1) with derivatives per texel (docs/conventions.md): a ramp of
slope s per texel gives exactly (-k s, 0, 1) / |.| for every kernel, because each kernel is the outer
product of a derivative with unit gain on a ramp and a smoothing that sums to one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..codec import _dither_seed, encode
from ..conventions import GreenChannel, parse_green
from ..errors import NormalkitError
from .options import DEFAULTS, DETAIL_PRESETS, KERNEL_NAMES, MAX_BANDS, GenerateOptions

# (derivative, smoothing) pairs; the derivative has sum(i * d[i]) = 1, the smoothing sums to 1.
_D3 = np.array([-0.5, 0.0, 0.5], np.float32)
KERNELS: dict[str, tuple[NDArray, NDArray]] = {
    "central": (_D3, np.array([0.0, 1.0, 0.0], np.float32)),
    "sobel": (_D3, np.array([1, 2, 1], np.float32) / 4),
    "scharr": (_D3, np.array([3, 10, 3], np.float32) / 16),
    "prewitt": (_D3, np.array([1, 1, 1], np.float32) / 3),
    "sobel5": (np.array([-1, -2, 0, 2, 1], np.float32) / 8, np.array([1, 4, 6, 4, 1], np.float32) / 16),
}
assert set(KERNELS) == set(KERNEL_NAMES), "the kernels and their declared names differ"


def band_sigma(i: int) -> float:
    """Gaussian sigma in texels of detail band ``i``: 0 for the finest, then 1, 2, 4, 8 ..."""
    return 0.0 if i == 0 else float(2 ** (i - 1))


def _check_height(height: NDArray) -> NDArray:
    h = np.asarray(height)
    if h.ndim != 2:
        raise NormalkitError(f"height: expected shape (H, W), got {h.shape}")
    if not (np.issubdtype(h.dtype, np.floating) or h.dtype in (np.uint8, np.uint16)):
        raise NormalkitError(f"height: expected float, uint8 or uint16, got {h.dtype}")
    if np.issubdtype(h.dtype, np.floating) and not np.isfinite(h).all():
        raise NormalkitError("height: holds NaN or inf")
    return np.ascontiguousarray(h)


def normals_from_height(
    height: NDArray,
    *,
    strength: float = DEFAULTS.strength,
    kernel: str = DEFAULTS.kernel,
    edges: str = DEFAULTS.edges,
    scales: str | tuple[float, ...] | list[float] | None = None,
    min_z: float = DEFAULTS.min_z,
    y: str | GreenChannel = GreenChannel.OPENGL,
    bits: int | None = None,
    dither: bool = False,
    seed: int = 0,
    out: NDArray | None = None,
) -> NDArray:
    """Tangent-space normals from a height field.

    Parameters
    ----------
    height : (H, W) float32 in [0, 1], or uint8 / uint16 (read as value / max)
    strength : float
        k in n ∝ (-k ∂h/∂x, -k ∂h/∂y_up, 1), derivatives per texel (default: see
        :mod:`normalkit.generate.options`).
    kernel : {'central', 'sobel', 'sobel5', 'scharr', 'prewitt'}
        All scaled to unit gain on a ramp, so changing the kernel changes the noise, not the look.
    edges : {'wrap', 'clamp'}
        'wrap' for tileable textures; 'clamp' uses one-sided differences at the border.
    scales : preset name or weights, optional
        Multi-scale detail: band i is the derivative of the height blurred with
        sigma = :func:`band_sigma` (i); bands are mixed with these weights (normalised to sum 1, so a
        ramp keeps its slope). Names: see ``DETAIL_PRESETS``.
    min_z : float in [0, 1)
        Largest slope: tilts are limited so that n.z >= min_z.
    y : {'opengl', 'directx'}
        Green convention of the result (the library works in 'opengl', Y+).
    bits : {None, 8, 16}
        None returns float32 vectors; 8 or 16 returns them encoded (docs/conventions.md, round half up) in the
        same pass, which skips the float copy of the whole map.
    dither, seed : bool, int
        Triangular dither before rounding (integer output only), reproducible for a given seed.
    out : (H, W, 3) or (H, W, 4) array of the output's dtype, optional
        Where to write the result; a fourth channel is left as it is (an RGBA buffer with alpha already set,
        as the studio sends to the page). Returned.

    Returns
    -------
    (H, W, 3) float32 unit vectors, or uint8 / uint16 texels when ``bits`` is given

    Examples
    --------
    A ramp rising by 0.25 per texel to the right, strength 2: n ∝ (-0.5, 0, 1) with any kernel.

    >>> import numpy as np
    >>> ramp = np.tile(np.arange(8, dtype=np.float32) * 0.25, (8, 1))
    >>> n = normals_from_height(ramp, strength=2.0, edges="clamp")
    >>> [round(float(v), 4) for v in n[4, 4]]
    [-0.4472, 0.0, 0.8944]
    >>> normals_from_height(np.zeros((4, 4), np.float32), bits=8)[0, 0].tolist()  # flat
    [128, 128, 255]
    """
    from .._native import gradient as gradient_kernel  # native/kernels.cpp
    from .._native import normals as normals_kernel

    h = _check_height(height)
    strength, kernel, edges, min_z, dither = GenerateOptions.checked(strength=strength, kernel=kernel, edges=edges,
                                                                     min_z=min_z, dither=dither)
    d, s = KERNELS[kernel]
    need = d.shape[0]
    if h.shape[0] < need or h.shape[1] < need:
        raise NormalkitError(f"height: kernel {kernel!r} needs at least {need}x{need} texels, got {h.shape}")
    directx = parse_green(y) is GreenChannel.DIRECTX  # stored flipped by the kernel (integers: max - c)
    scale = {np.dtype(np.uint8): 1 / 255, np.dtype(np.uint16): 1 / 65535}.get(h.dtype, 1.0)
    wrap = edges == "wrap"
    if bits is not None:
        (bits,) = GenerateOptions.checked(bits=bits)
    weights = _weights(scales)
    dtype = {None: np.float32, 8: np.uint8, 16: np.uint16}[bits]
    if out is not None and (out.dtype != dtype or out.shape[:2] != h.shape or out.ndim != 3
                            or out.shape[2] not in (3, 4) or not out.flags.c_contiguous):
        raise NormalkitError(f"out: expected a C-contiguous {h.shape + (3,)} or {h.shape + (4,)} {np.dtype(dtype)} "
                             f"array, got {out.shape} {out.dtype}")
    if len(weights) == 1:
        out = np.empty(h.shape + (3,), dtype) if out is None else out
        maxv = 0.0 if bits is None else float(2**bits - 1)
        normals_kernel(h, np.float32(scale), wrap, d, s, float(strength), 1 if directx else -1, float(min_z), maxv,
                       _dither_seed(dither and bits is not None, seed), _blocks(), out)
        return out
    from scipy.ndimage import gaussian_filter

    hf = h.astype(np.float32) * np.float32(scale)
    acc = np.zeros(h.shape + (2,), np.float32)
    for i, wgt in enumerate(weights):
        if wgt == 0:
            continue
        sigma = band_sigma(i)
        if sigma > max(h.shape):
            raise NormalkitError(f"scales: band {i} blurs with sigma {sigma:g} texels, more than the image's size "
                                 f"{h.shape[1]}x{h.shape[0]}; give fewer bands")
        band = gaussian_filter(hf, sigma, mode="wrap" if wrap else "reflect") if sigma else hf
        gradient_kernel(np.ascontiguousarray(band, np.float32), np.float32(1.0), wrap, d, s, np.float32(wgt),
                        _blocks(), acc)
    if bits is None:
        result = normals_from_gradient(acc, strength=strength, min_z=min_z, y=y)
    else:  # quantised as OpenGL, the green flipped in the integer domain (as the single-band kernel does)
        normals = normals_from_gradient(acc, strength=strength, min_z=min_z, y="opengl")
        result = encode(normals, bits=bits, dither=dither, seed=seed, y=y)
    if out is None:
        return result
    out[..., :3] = result
    return out


def preload(height_dtype: type = np.uint8, bits: int | None = 8) -> None:
    """Import the compiled kernels (native/kernels.cpp: a shared library, a few milliseconds) and run them once
    on a tiny input; the CLI does it on a thread while the input image decodes."""
    normals_from_height(np.zeros((5, 5), height_dtype), bits=bits)


def _blocks() -> int:
    """Row blocks per kernel call: a few per thread, so uneven cores still finish together."""
    from .._native import threads

    return 16 * threads()


def _weights(scales: str | tuple[float, ...] | list[float] | None) -> tuple[float, ...]:
    if scales is None:
        return (1.0,)
    if isinstance(scales, str):
        if scales not in DETAIL_PRESETS:
            raise NormalkitError(f"scales: expected one of {', '.join(DETAIL_PRESETS)}, got {scales!r}")
        w = DETAIL_PRESETS[scales]
    else:
        w = tuple(float(v) for v in scales)
    if not w or any(v < 0 or not np.isfinite(v) for v in w) or not 0 < sum(w) < np.inf:
        raise NormalkitError(f"scales: expected non-negative weights with a positive, finite sum, got {scales!r}")
    if len(w) > MAX_BANDS:
        raise NormalkitError(f"scales: at most {MAX_BANDS} bands (sigma up to {band_sigma(MAX_BANDS - 1):g} texels), "
                             f"got {len(w)}")
    total = sum(w)
    return tuple(v / total for v in w)


def normals_from_gradient(
    gradient: NDArray, *, strength: float = 1.0, min_z: float = 0.0, y: str | GreenChannel = "opengl"
) -> NDArray:
    """Normals from a gradient field.

    gradient : (H, W, 2) float, (∂h/∂x, ∂h/∂row) per texel, row pointing down the image.
    Returns (H, W, 3) float32 unit normals in convention ``y``.
    """
    g = np.asarray(gradient, np.float32)
    if g.ndim != 3 or g.shape[2] != 2:
        raise NormalkitError(f"gradient: expected shape (H, W, 2), got {g.shape}")
    nx = -strength * g[..., 0]
    ny = parse_green(y).y_sign * strength * g[..., 1]
    q = nx * nx + ny * ny
    if min_z > 0:
        lim = 1.0 / (min_z * min_z) - 1.0
        f = np.sqrt(np.minimum(1.0, lim / np.maximum(q, 1e-30)))
        nx, ny, q = nx * f, ny * f, np.minimum(q, lim)
    inv = 1.0 / np.sqrt(1.0 + q)
    return np.stack([nx * inv, ny * inv, inv], axis=-1).astype(np.float32)
