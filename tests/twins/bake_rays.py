"""Twin of native/kernels.cpp's closest point (was normalkit.bake.rays' numba kernels)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _closest(points, pos, faces, cand, tri_out, bary_out):  # pragma: no cover
    for q in range(points.shape[0]):
        best = np.inf
        p = points[q]
        for c in range(cand.shape[1]):
            f = cand[q, c]
            a, b, cc = pos[faces[f, 0]], pos[faces[f, 1]], pos[faces[f, 2]]
            w = _closest_bary(p, a, b, cc)
            x = w[0] * a + w[1] * b + w[2] * cc
            d = np.sum((x - p) ** 2)
            if d < best:
                best = d
                tri_out[q] = f
                bary_out[q] = w


@numba.njit(cache=True)
def _closest_bary(p, a, b, c):  # pragma: no cover - Ericson, Real-Time Collision Detection 5.1.5
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.dot(ab, ap), np.dot(ac, ap)
    if d1 <= 0 and d2 <= 0:
        return np.array([1.0, 0.0, 0.0])
    bp = p - b
    d3, d4 = np.dot(ab, bp), np.dot(ac, bp)
    if d3 >= 0 and d4 <= d3:
        return np.array([0.0, 1.0, 0.0])
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        v = d1 / (d1 - d3)
        return np.array([1 - v, v, 0.0])
    cp = p - c
    d5, d6 = np.dot(ab, cp), np.dot(ac, cp)
    if d6 >= 0 and d5 <= d6:
        return np.array([0.0, 0.0, 1.0])
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        w = d2 / (d2 - d6)
        return np.array([1 - w, 0.0, w])
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return np.array([0.0, 1 - w, w])
    den = 1.0 / (va + vb + vc)
    v, w = vb * den, vc * den
    return np.array([1 - v - w, v, w])
