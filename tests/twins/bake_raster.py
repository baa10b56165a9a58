"""Twin of native/kernels.cpp's UV rasterisation (was normalkit.bake.raster's numba kernels)."""

from __future__ import annotations

import numba
import numpy as np

MAX_TILES = 16


@numba.njit(cache=True)
def _seg_dist2(px, py, ax, ay, bx, by):  # pragma: no cover
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = 0.0 if den == 0 else min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / den))
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return ex * ex + ey * ey


@numba.njit(cache=True)
def _rasterize(uv, faces, width, height, offset_x, offset_y, dilate, tri, bary, dist2,
               inside_count):  # pragma: no cover
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        # the UV tiles the triangle (and its dilation) reaches: a REPEAT sampler reads each of them in [0, 1)
        pad_u, pad_v = (dilate + 1.0) / width, (dilate + 1.0) / height
        tu0 = int(np.floor(min(uv[a, 0], uv[b, 0], uv[c, 0]) - pad_u))
        tu1 = int(np.floor(max(uv[a, 0], uv[b, 0], uv[c, 0]) + pad_u))
        tv0 = int(np.floor(min(uv[a, 1], uv[b, 1], uv[c, 1]) - pad_v))
        tv1 = int(np.floor(max(uv[a, 1], uv[b, 1], uv[c, 1]) + pad_v))
        if (tu1 - tu0 + 1) * (tv1 - tv0 + 1) > MAX_TILES:  # spans many repeats: its centroid's tile only
            tu0 = tu1 = int(np.floor((uv[a, 0] + uv[b, 0] + uv[c, 0]) / 3))
            tv0 = tv1 = int(np.floor((uv[a, 1] + uv[b, 1] + uv[c, 1]) / 3))
        for tu in range(tu0, tu1 + 1):
            for tv in range(tv0, tv1 + 1):
                _triangle(uv, width, height, offset_x, offset_y, dilate, tri, bary, dist2, inside_count, f, a, b, c,
                          tu, tv)


@numba.njit(cache=True)
def _triangle(uv, width, height, offset_x, offset_y, dilate, tri, bary, dist2, inside_count, f, a, b, c, tu,
              tv):  # pragma: no cover
    """Rasterise triangle f moved by (-tu, -tv) UV tiles."""
    # texel space: the centre of texel (i, j) sits at (j, i)
    ax, ay = (uv[a, 0] - tu) * width - 0.5 - offset_x, (uv[a, 1] - tv) * height - 0.5 - offset_y
    bx, by = (uv[b, 0] - tu) * width - 0.5 - offset_x, (uv[b, 1] - tv) * height - 0.5 - offset_y
    cx, cy = (uv[c, 0] - tu) * width - 0.5 - offset_x, (uv[c, 1] - tv) * height - 0.5 - offset_y
    area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
    if abs(area) < 1e-12:
        return  # no UV area: covers nothing
    j0 = max(int(np.floor(min(ax, bx, cx) - dilate)), 0)
    j1 = min(int(np.ceil(max(ax, bx, cx) + dilate)), width - 1)
    i0 = max(int(np.floor(min(ay, by, cy) - dilate)), 0)
    i1 = min(int(np.ceil(max(ay, by, cy) + dilate)), height - 1)
    inv = 1.0 / area
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            px, py = float(j), float(i)
            w0 = ((bx - px) * (cy - py) - (cx - px) * (by - py)) * inv
            w1 = ((cx - px) * (ay - py) - (ax - px) * (cy - py)) * inv
            w2 = 1.0 - w0 - w1
            if w0 >= -1e-9 and w1 >= -1e-9 and w2 >= -1e-9:
                if dist2[i, j] == 0.0 and tri[i, j] >= 0 and min(w0, w1, w2) > 1e-7:
                    inside_count[i, j] += 1  # a second triangle strictly covers this centre: overlap
                if dist2[i, j] > 0.0 or tri[i, j] < 0:
                    tri[i, j] = f
                    bary[i, j, 0], bary[i, j, 1], bary[i, j, 2] = w0, w1, w2
                    dist2[i, j] = 0.0
                    inside_count[i, j] += 1
                continue
            if dilate <= 0 or dist2[i, j] == 0.0:
                continue
            d2 = min(_seg_dist2(px, py, ax, ay, bx, by), _seg_dist2(px, py, bx, by, cx, cy),
                     _seg_dist2(px, py, cx, cy, ax, ay))
            if d2 <= dilate * dilate and d2 < dist2[i, j]:
                tri[i, j] = f
                bary[i, j, 0], bary[i, j, 1], bary[i, j, 2] = w0, w1, w2
                dist2[i, j] = d2
