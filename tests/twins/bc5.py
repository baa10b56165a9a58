"""Twin of native/kernels.cpp's BC5 encoder (was normalkit.maps._bc5; numba): its search and arithmetic, in order.
The rules of the search (qualities, the joint pass, the cost per texel) are stated once, in normalkit.maps._bc5."""

from __future__ import annotations

import numba
import numpy as np

QUALITY = {"fast": 0, "normal": 1, "best": 2}
WALK = 1  #: local-search moves of the normal quality (each looks at 8 pairs)
JOINT_WALK = 1  #: moves of the joint pass at the normal quality


@numba.njit(inline="always", cache=True)
def _palette(e0, e1, pal):  # pragma: no cover - compiled
    pal[0] = e0
    pal[1] = e1
    if e0 > e1:
        for i in range(1, 7):
            pal[i + 1] = ((7 - i) * e0 + i * e1) // 7
    else:  # e0 == e1 only here (a constant block): the 6-value mode, whose interpolants are e0 too
        for i in range(1, 5):
            pal[i + 1] = ((5 - i) * e0 + i * e1) // 5
        pal[6] = 0
        pal[7] = 255


@numba.njit(inline="always", cache=True)
def _cost(d, other, power):  # pragma: no cover - compiled
    """A texel's cost for an error d in this channel and other (the other channel's squared error)."""
    if power == 2.0:
        return d * d
    s = d * d + other  # power 1.5: s^(3/4), by two square roots (a pow costs ten times more)
    return np.sqrt(s) * np.sqrt(np.sqrt(s))


@numba.njit(inline="always", cache=True)
def _fit(t, other, e0, e1, power, pal, idx):  # pragma: no cover - compiled
    """Nearest palette entry per texel (the cost grows with |d|, so nearest is cheapest whatever the power);
    the block's total cost. In the 8-value mode the palette runs e0, p2 .. p7, e1 in steps of about
    (e0 - e1) / 7: the nearest is within one of the rounded step, so three entries are looked at, not eight."""
    _palette(e0, e1, pal)
    total = 0.0
    ramp = e0 > e1  # else the constant block's 6-value mode: all eight entries looked at
    step = 7.0 / (e0 - e1) if ramp else 0.0
    for k in range(16):
        first, last = 0, 7
        if ramp:
            j = min(7, max(0, int(np.floor((e0 - t[k]) * step + 0.5))))  # the position along e0 -> e1
            first, last = max(0, j - 1), min(7, j + 1)
        best = 1e300
        bi = 0
        for jj in range(first, last + 1):
            i = (0 if jj == 0 else (1 if jj == 7 else jj + 1)) if ramp else jj  # position -> index
            d = abs(pal[i] - t[k])
            if d < best:
                best = d
                bi = i
        total += _cost(best, other[k], power)
        idx[k] = bi
    return total


@numba.njit(inline="always", cache=True)
def _refit(t, idx, pal):  # pragma: no cover - compiled
    """Least-squares endpoints for the indices (the weight of e0 in each palette entry), rounded: (e0, e1)."""
    a00 = 0.0
    a01 = 0.0
    a11 = 0.0
    b0 = 0.0
    b1 = 0.0
    for k in range(16):
        i = idx[k]
        w = 1.0 if i == 0 else (0.0 if i == 1 else (8 - i) / 7.0)  # palette entry i = w e0 + (1 - w) e1
        a00 += w * w
        a01 += w * (1 - w)
        a11 += (1 - w) * (1 - w)
        b0 += w * t[k]
        b1 += (1 - w) * t[k]
    det = a00 * a11 - a01 * a01
    if abs(det) < 1e-9:
        return -1, -1
    e0 = (b0 * a11 - b1 * a01) / det
    e1 = (b1 * a00 - b0 * a01) / det
    return min(255, max(0, int(np.floor(e0 + 0.5)))), min(255, max(0, int(np.floor(e1 + 0.5))))


@numba.njit(inline="always", cache=True)
def _try(t, other, power, n0, n1, best, b0, b1, pal, idx, best_idx):  # pragma: no cover - compiled
    """The pair (n0, n1) if it costs less than the best so far (its indices into best_idx): (cost, e0, e1)."""
    if n0 <= n1 or n0 > 255 or n1 < 0:
        return best, b0, b1
    c = _fit(t, other, n0, n1, power, pal, idx)
    if c >= best:
        return best, b0, b1
    for k in range(16):
        best_idx[k] = idx[k]
    return c, n0, n1


@numba.njit(cache=True)
def _walk(t, other, power, b0, b1, best, pal, idx, best_idx, steps):  # pragma: no cover - compiled
    """From (b0, b1), move to the best pair within one step while one is better (at most ``steps`` moves)."""
    for _ in range(steps):
        c0, c1 = b0, b1
        for d0 in range(-1, 2):
            for d1 in range(-1, 2):
                if d0 != 0 or d1 != 0:
                    best, b0, b1 = _try(t, other, power, c0 + d0, c1 + d1, best, b0, b1, pal, idx, best_idx)
        moved = b0 != c0 or b1 != c1
        if not moved:
            break
    return b0, b1, best


@numba.njit(cache=True)
def _channel(t, other, power, quality, pal, idx, best_idx):  # pragma: no cover - compiled
    """Best (e0, e1) of one channel of one block; its indices in best_idx; returns (e0, e1, cost)."""
    lo = 255.0
    hi = 0.0
    for k in range(16):
        lo = min(lo, t[k])
        hi = max(hi, t[k])
    e1 = min(255, max(0, int(np.floor(lo + 0.5))))
    e0 = min(255, max(0, int(np.floor(hi + 0.5))))
    if e0 <= e1:  # a constant block (to the step): e0 == e1, every texel on it
        for k in range(16):
            best_idx[k] = 0
        return e1, e1, _fit(t, other, e1, e1, power, pal, best_idx)
    best = _fit(t, other, e0, e1, power, pal, best_idx)
    b0, b1 = e0, e1
    rounds = 1 if quality == 0 else 8
    for _ in range(rounds):  # least-squares refits of the endpoints to the indices
        r0, r1 = _refit(t, best_idx, pal)
        if r0 <= r1 or (r0 == b0 and r1 == b1):
            break
        c = _fit(t, other, r0, r1, power, pal, idx)
        if c >= best:
            break
        best, b0, b1 = c, r0, r1
        for k in range(16):
            best_idx[k] = idx[k]
    if quality == 0 or (quality == 1 and hi - lo <= 7.0):  # palette steps of one: the refit is as good
        return b0, b1, best
    if quality == 1:  # insets of the extremes (outliers cost less than the palette's spacing), refit, walk
        span = hi - lo
        for i in range(3):
            for j in range(3):
                if i != 0 or j != 0:
                    best, b0, b1 = _try(t, other, power, int(np.floor(hi - i * span / 12 + 0.5)),
                                        int(np.floor(lo + j * span / 12 + 0.5)), best, b0, b1, pal, idx, best_idx)
        r0, r1 = _refit(t, best_idx, pal)
        if r0 != b0 or r1 != b1:
            best, b0, b1 = _try(t, other, power, r0, r1, best, b0, b1, pal, idx, best_idx)
        return _walk(t, other, power, b0, b1, best, pal, idx, best_idx, WALK)
    reach = 2 + int((hi - lo) / 8)  # best: every pair near the extremes
    for n0 in range(max(1, e0 - reach), min(255, e0 + 2) + 1):
        for n1 in range(max(0, e1 - 2), min(254, e1 + reach) + 1):
            best, b0, b1 = _try(t, other, power, n0, n1, best, b0, b1, pal, idx, best_idx)
    return b0, b1, best


@numba.njit(inline="always", cache=True)
def _store(out, offset, e0, e1, idx):  # pragma: no cover - compiled
    out[offset] = e0
    out[offset + 1] = e1
    bits = 0
    for k in range(16):
        bits |= np.int64(idx[k]) << (3 * k)
    for j in range(6):
        out[offset + 2 + j] = (bits >> (8 * j)) & 0xFF


@numba.njit(inline="always", cache=True)
def _target(n, y, x, c, flip):  # pragma: no cover - compiled
    """The stored value a texel's component aims at: (v + 1) * 127.5 in [0, 255], DirectX's green as 255 - g."""
    hh, w = n.shape[0], n.shape[1]
    v = (np.float64(n[min(y, hh - 1), min(x, w - 1), c]) + 1.0) * 127.5  # a partial block repeats its edge
    v = min(255.0, max(0.0, v))
    return 255.0 - v if flip else v


@numba.njit(inline="always", cache=True)
def _angle(n, yy, xx, gx, gy):  # pragma: no cover - compiled
    """Degrees between the texel's vector and what a shader rebuilds from the stored (gx, gy) (Y+): x, y =
    g * 2/255 - 1, z = sqrt(max(0, 1 - x² - y²)), normalised; 2 asin(|a - b| / 2), all in float32 as
    compress.texels_to_normals and angular_error compute it from a decoder's texels."""
    two = np.float32(2.0 / 255.0)
    one = np.float32(1.0)
    x = np.float32(gx) * two - one
    y = np.float32(gy) * two - one
    z = np.sqrt(max(np.float32(0.0), one - x * x - y * y))
    length = np.sqrt(x * x + y * y + z * z)
    if length > np.float32(1e-12):
        x, y, z = x / length, y / length, z / length
    else:
        x, y, z = np.float32(0.0), np.float32(0.0), one
    d0 = np.float32(n[yy, xx, 0]) - x
    d1 = np.float32(n[yy, xx, 1]) - y
    d2 = np.float32(n[yy, xx, 2]) - z
    half = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) * np.float32(0.5)
    return np.float32(np.degrees(np.float32(2.0) * np.arcsin(min(half, one))))


@numba.njit(parallel=True, cache=True)
def bc5_kernel(n, flip, quality, out, angles):  # pragma: no cover - compiled
    """n: (H, W, 3) float32 unit vectors (Y+); flip: store the green as DirectX does; out: 16 bytes per block,
    blocks row by row (a partial block at the right or bottom edge repeats the edge texels); angles: (H, W)
    float32, each texel's error as a shader sees the block (or (0, 0): not measured)."""
    bh = (n.shape[0] + 3) // 4
    bw = (n.shape[1] + 3) // 4
    for by in numba.prange(bh):
        pal = np.empty(8, np.int64)
        px = np.empty(8, np.int64)
        py = np.empty(8, np.int64)
        idx = np.empty(16, np.int64)
        ix = np.empty(16, np.int64)
        iy = np.empty(16, np.int64)
        vx = np.empty(16, np.float64)
        vy = np.empty(16, np.float64)
        ox = np.zeros(16, np.float64)
        oy = np.zeros(16, np.float64)
        for bx in range(bw):
            for k in range(16):
                vx[k] = _target(n, 4 * by + k // 4, 4 * bx + k % 4, 0, False)
                vy[k] = _target(n, 4 * by + k // 4, 4 * bx + k % 4, 1, flip)
                ox[k] = 0.0
                oy[k] = 0.0
            x0, x1, _ = _channel(vx, ox, 2.0, quality, pal, idx, ix)
            y0, y1, _ = _channel(vy, oy, 2.0, quality, pal, idx, iy)
            if quality > 0 and x0 - x1 > 7 and y0 - y1 > 7:  # the joint pass: each channel given the other's error,
                _palette(y0, y1, pal)                      # from the pair it has, one step at a time
                for k in range(16):
                    oy[k] = (pal[iy[k]] - vy[k]) ** 2
                c = _fit(vx, oy, x0, x1, 1.5, pal, ix)
                x0, x1, _ = _walk(vx, oy, 1.5, x0, x1, c, pal, idx, ix, JOINT_WALK if quality == 1 else 8)
                _palette(x0, x1, pal)
                for k in range(16):
                    ox[k] = (pal[ix[k]] - vx[k]) ** 2
                c = _fit(vy, ox, y0, y1, 1.5, pal, iy)
                y0, y1, _ = _walk(vy, ox, 1.5, y0, y1, c, pal, idx, iy, JOINT_WALK if quality == 1 else 8)
            o = (by * bw + bx) * 16
            _store(out, o, x0, x1, ix)
            _store(out, o + 8, y0, y1, iy)
            if angles.shape[0]:  # the error, in the same pass: the texels this block decodes to
                _palette(x0, x1, px)
                _palette(y0, y1, py)
                for k in range(16):
                    yy, xx = 4 * by + k // 4, 4 * bx + k % 4
                    if yy < n.shape[0] and xx < n.shape[1]:
                        gy = py[iy[k]]
                        angles[yy, xx] = _angle(n, yy, xx, px[ix[k]], 255 - gy if flip else gy)


