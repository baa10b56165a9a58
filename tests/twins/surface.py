"""Twin of native/kernels.cpp's ambient occlusion of a height field (was normalkit.generate.surface's numba kernel)."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(inline="always", cache=True)
def _sample(h, x, y, wrap):  # pragma: no cover - compiled
    """Bilinear sample of h at (x, y) texels (x along columns), wrapped or clamped to the border."""
    hh, w = h.shape
    x0 = math.floor(x)
    y0 = math.floor(y)
    fx = x - x0
    fy = y - y0
    if wrap:
        xa, xb = x0 % w, (x0 + 1) % w
        ya, yb = y0 % hh, (y0 + 1) % hh
    else:
        xa, xb = min(max(x0, 0), w - 1), min(max(x0 + 1, 0), w - 1)
        ya, yb = min(max(y0, 0), hh - 1), min(max(y0 + 1, 0), hh - 1)
    top = h[ya, xa] * (1.0 - fx) + h[ya, xb] * fx
    bottom = h[yb, xa] * (1.0 - fx) + h[yb, xb] * fx
    return top * (1.0 - fy) + bottom * fy


@numba.njit(parallel=True, cache=True)
def ao_kernel(h, cos_d, sin_d, radius, wrap, out):  # pragma: no cover - compiled
    """out[y, x] = mean over directions of 1 / (1 + m^2), m the steepest rise within radius (texels)."""
    hh, w = h.shape
    n = cos_d.shape[0]
    for y in numba.prange(hh):
        for x in range(w):
            here = np.float64(h[y, x])
            total = 0.0
            for k in range(n):
                m = 0.0
                for s in range(1, radius + 1):
                    rise = (_sample(h, x + s * cos_d[k], y + s * sin_d[k], wrap) - here) / s
                    if rise > m:
                        m = rise
                total += 1.0 / (1.0 + m * m)
            out[y, x] = total / n
