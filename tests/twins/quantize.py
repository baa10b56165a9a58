"""Twin of native/kernels.cpp's quantisation (was normalkit._quantize; numba). The rule is that of
:mod:`normalkit.codec` (docs/conventions.md): ``c = floor((n / 2 + 1/2) * (2^bits - 1) + 1/2)``, and DirectX's green
is the OpenGL texel flipped in the integer domain, ``(2^bits - 1) - c`` (exactly invertible)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(inline="always", cache=True)
def tpdf_noise(seed, y, x, c):  # pragma: no cover - compiled
    """Triangular noise in (-1, 1) steps, a pure function of (seed, y, x, c): reproducible, no array."""
    k = (np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(y) * np.uint64(0x85EBCA6B)
         + np.uint64(x) * np.uint64(0xC2B2AE35) + np.uint64(c) * np.uint64(0x27D4EB2F)) & np.uint64(0xFFFFFFFF)
    u = np.float32(0.0)
    for sign in (1.0, -1.0):  # two lowbias32 hashes, subtracted
        k ^= k >> np.uint64(16)
        k = (k * np.uint64(0x7FEB352D)) & np.uint64(0xFFFFFFFF)
        k ^= k >> np.uint64(15)
        k = (k * np.uint64(0x846CA68B)) & np.uint64(0xFFFFFFFF)
        k ^= k >> np.uint64(16)
        u += np.float32(sign) * np.float32(k) * np.float32(1.0 / 4294967296.0)
    return u


@numba.njit(inline="always", cache=True)
def store_row(vals, y, maxv, seed, flip, out):  # pragma: no cover - compiled
    """Write one row of vectors (W, C) float32 into ``out[y]``: as is when maxv == 0, else quantised
    with round-half-up, ``c = floor((v / 2 + 1/2) * maxv + 1/2 [+ noise])``, clipped to [0, maxv].
    ``seed < 0`` means no dither. ``flip >= 0`` is a channel stored flipped (DirectX's green): ``maxv - c``
    for integers, ``-v`` for floats."""
    w, c = vals.shape
    if maxv == 0:
        for x in range(w):
            for k in range(c):
                out[y, x, k] = vals[x, k]
        if flip >= 0:
            for x in range(w):
                out[y, x, flip] = -vals[x, flip]
        return
    half = np.float32(0.5)
    m = np.float32(maxv)
    zero = np.float32(0.0)
    if seed < 0:  # the common case, branch-free so it vectorises; the cast truncates = floor for v >= 0
        for x in range(w):
            for k in range(c):
                out[y, x, k] = min(max((vals[x, k] * half + half) * m + half, zero), m)
    else:
        for x in range(w):
            for k in range(c):
                v = np.floor((vals[x, k] * half + half) * m + half + tpdf_noise(seed, y, x, k))
                out[y, x, k] = min(max(v, zero), m)
    if flip >= 0:  # in the integer domain: exactly invertible, so a convert there and back is the same bytes
        for x in range(w):
            out[y, x, flip] = m - np.float32(out[y, x, flip])


@numba.njit(parallel=True, cache=True)
def encode_kernel(n, maxv, seed, flip, out):  # pragma: no cover - compiled
    for y in numba.prange(n.shape[0]):
        store_row(n[y], y, maxv, seed, flip, out)


@numba.njit(parallel=True, cache=True)
def renormalize_kernel(n, out):  # pragma: no cover - compiled
    """out = n / |n| per vector of (H, W, 3) float32, in the order and precision of codec.renormalize's NumPy
    expression (so the same bits): |n| = sqrt((x*x + y*y) + z*z) in float32; where that overflows, the float64
    length rounded to float32; lengths <= 1e-12 (and NaN) give (0, 0, 1)."""
    h, w = n.shape[0], n.shape[1]
    tiny = np.float32(1e-12)
    for yy in numba.prange(h):
        for xx in range(w):
            a = n[yy, xx, 0]
            b = n[yy, xx, 1]
            c = n[yy, xx, 2]
            length = np.sqrt(a * a + b * b + c * c)
            if not np.isfinite(length):
                a64, b64, c64 = np.float64(a), np.float64(b), np.float64(c)
                length = np.float32(np.sqrt(a64 * a64 + b64 * b64 + c64 * c64))
            if length > tiny:
                out[yy, xx, 0] = a / length
                out[yy, xx, 1] = b / length
                out[yy, xx, 2] = c / length
            else:
                out[yy, xx, 0] = 0.0
                out[yy, xx, 1] = 0.0
                out[yy, xx, 2] = 1.0
