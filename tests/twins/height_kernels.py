"""Twin of native/kernels.cpp's normals from height (was normalkit.generate._kernels; numba).

Each output row keeps a small window of 2r+1 padded float32 rows, so there is no padded copy of the
whole image: the 8-bit height is converted on the fly. Edges:

* wrap: indices wrap around (tileable textures);
* clamp: the height is extended by point reflection, h[-k] = 2 h[0] - h[k]. A central difference at
  the border then equals the one-sided difference h[1] - h[0], and every kernel stays exact on ramps.
"""

from __future__ import annotations

import numba
import numpy as np

from .quantize import store_row


@numba.njit(inline="always", cache=True)
def _fill_row(h, yy, scale, r, wrap, buf):  # pragma: no cover - compiled
    """Put row ``yy`` (already inside the image) of ``h``, padded by r on each side, into ``buf``."""
    w = h.shape[1]
    for x in range(w):
        buf[r + x] = h[yy, x] * scale
    for k in range(1, r + 1):
        if wrap:
            buf[r - k] = buf[r + (w - k) % w]
            buf[r + w - 1 + k] = buf[r + (k - 1) % w]
        else:
            buf[r - k] = 2 * buf[r] - buf[r + k]
            buf[r + w - 1 + k] = 2 * buf[r + w - 1] - buf[r + w - 1 - k]


@numba.njit(inline="always", cache=True)
def _gradient_row(h, y, scale, wrap, d, s, rows, gx, gy):  # pragma: no cover - compiled
    """Gradient of row y: gx along +x (image right), gy along +row (image down), per texel."""
    hh, w = h.shape
    r = d.shape[0] // 2
    for j in range(-r, r + 1):
        yy = y + j
        if wrap:
            _fill_row(h, yy % hh, scale, r, True, rows[j + r])
        elif 0 <= yy < hh:
            _fill_row(h, yy, scale, r, False, rows[j + r])
    if not wrap:  # rows outside the image by point reflection about the edge row
        for j in range(-r, r + 1):
            yy = y + j
            if yy < 0:
                e, m = -y, -yy - y  # edge row 0 and its mirror row -yy, as window offsets
                for x in range(w + 2 * r):
                    rows[j + r, x] = 2 * rows[e + r, x] - rows[m + r, x]
            elif yy >= hh:
                e, m = hh - 1 - y, 2 * (hh - 1) - yy - y
                for x in range(w + 2 * r):
                    rows[j + r, x] = 2 * rows[e + r, x] - rows[m + r, x]
    # separable: vertical smoothing / derivative first, then horizontal derivative / smoothing
    vs = rows[2 * r + 1]
    vd = rows[2 * r + 2]
    vs[:] = 0
    vd[:] = 0
    for j in range(2 * r + 1):
        sj = s[j]
        dj = d[j]
        for x in range(w + 2 * r):
            vs[x] += sj * rows[j, x]
            vd[x] += dj * rows[j, x]
    gx[:] = 0
    gy[:] = 0
    for i in range(2 * r + 1):
        di = d[i]
        si = s[i]
        for x in range(w):
            gx[x] += di * vs[x + i]
            gy[x] += si * vd[x + i]


@numba.njit(parallel=True, cache=True)
def normals_kernel(h, scale, wrap, d, s, strength, flip, min_z, maxv, seed, blocks, out):  # pragma: no cover
    """Normals straight from a height array of any numeric dtype, into ``out`` (H, W, 3).

    ``out`` is float32 (maxv == 0) or uint8/uint16 (maxv = 255/65535: quantised in the same pass, see
    :func:`normalkit.codec.store_row`), so an 8-bit map never needs a float copy of the whole image. The vectors
    are OpenGL's (Y+); ``flip`` 1 stores green as DirectX has it (see store_row), -1 as it is.
    """
    hh, w = h.shape
    r = d.shape[0] // 2
    blocks = min(hh, blocks)
    k = np.float32(strength)
    ky = k  # float32 throughout: a float64 scalar here halves the speed
    one = np.float32(1.0)
    clamp = min_z > 0
    lim = np.float32(1.0 / (min_z * min_z) - 1.0) if clamp else np.float32(0.0)
    for b in numba.prange(blocks):
        rows = np.empty((2 * r + 3, w + 2 * r), np.float32)  # window + 2 scratch rows
        gx = np.empty(w, np.float32)
        gy = np.empty(w, np.float32)
        vals = np.empty((w, 3), np.float32)
        for y in range(b * hh // blocks, (b + 1) * hh // blocks):
            _gradient_row(h, y, scale, wrap, d, s, rows, gx, gy)
            if clamp:  # limit the tilt so that n.z >= min_z
                for x in range(w):
                    nx = -k * gx[x]
                    ny = ky * gy[x]  # d/dy_up = -d/drow, and n_y = -k dh/dy_up
                    q = nx * nx + ny * ny
                    if q > lim:
                        f = np.sqrt(lim / q)
                        nx *= f
                        ny *= f
                        q = lim
                    inv = one / np.sqrt(one + q)
                    vals[x, 0] = nx * inv
                    vals[x, 1] = ny * inv
                    vals[x, 2] = inv
            else:  # branch-free, so it vectorises
                for x in range(w):
                    nx = -k * gx[x]
                    ny = ky * gy[x]
                    inv = one / np.sqrt(one + nx * nx + ny * ny)
                    vals[x, 0] = nx * inv
                    vals[x, 1] = ny * inv
                    vals[x, 2] = inv
            store_row(vals, y, maxv, seed, flip, out)


@numba.njit(parallel=True, cache=True)
def gradient_kernel(h, scale, wrap, d, s, weight, blocks, acc):  # pragma: no cover - compiled
    """acc[..., 0] += weight * dh/dx, acc[..., 1] += weight * dh/drow (for multi-scale detail)."""
    hh, w = h.shape
    r = d.shape[0] // 2
    blocks = min(hh, blocks)
    for b in numba.prange(blocks):
        rows = np.empty((2 * r + 3, w + 2 * r), np.float32)  # window + 2 scratch rows
        gx = np.empty(w, np.float32)
        gy = np.empty(w, np.float32)
        for y in range(b * hh // blocks, (b + 1) * hh // blocks):
            _gradient_row(h, y, scale, wrap, d, s, rows, gx, gy)
            for x in range(w):
                acc[y, x, 0] += weight * gx[x]
                acc[y, x, 1] += weight * gy[x]
