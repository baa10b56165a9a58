"""Procedural content for the lecture's figures: a field of rounded rocks and a brick wall.

Pure arrays, all tileable, all seeded: ``(albedo (H, W, 3) float32 sRGB in [0, 1], height (H, W)
float32 in [0, 1])``. The brick layout is returned too, so the renderer can build the same wall as
real per-brick geometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


def _smoothstep(e0: float, e1: float, x: NDArray) -> NDArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def value_noise(size: int, cells: int, seed: int) -> NDArray:
    """Tileable smooth noise in [0, 1]: a random lattice of ``cells`` x ``cells``, bicubic-smoothed."""
    rng = np.random.default_rng(seed)
    lattice = rng.random((cells, cells)).astype(np.float32)
    t = np.arange(size, dtype=np.float32) * cells / size
    i0 = np.floor(t).astype(int)
    f = _smoothstep(0.0, 1.0, t - i0)
    i1 = (i0 + 1) % cells
    i0 %= cells
    a = lattice[np.ix_(i0, i0)] * (1 - f)[None, :] + lattice[np.ix_(i0, i1)] * f[None, :]
    b = lattice[np.ix_(i1, i0)] * (1 - f)[None, :] + lattice[np.ix_(i1, i1)] * f[None, :]
    return (a * (1 - f)[:, None] + b * f[:, None]).astype(np.float32)


def rocks(size: int = 512, *, cells: int = 8, seed: int = 1) -> tuple[NDArray, NDArray]:
    """A tileable field of rounded rocks: each a dome on a jittered grid, the highest one wins."""
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij"), -1)
    centre = (grid + 0.5 + rng.uniform(-0.3, 0.3, (cells, cells, 2))) / cells  # (row, col) in [0, 1]
    radius = rng.uniform(0.45, 0.7, (cells, cells)) / cells
    tone = rng.uniform(0.6, 1.0, (cells, cells))
    yy, xx = (np.mgrid[0:size, 0:size].astype(np.float32) + 0.5) / size
    height: NDArray = np.zeros((size, size), np.float32)
    shade: NDArray = np.zeros((size, size), np.float32)
    cy0 = np.floor(yy * cells).astype(int)
    cx0 = np.floor(xx * cells).astype(int)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ny, nx = cy0 + dy, cx0 + dx  # neighbour cell, unwrapped
            cy, cx = ny % cells, nx % cells
            c_y = centre[cy, cx, 0] + (ny - cy) / cells  # its centre, shifted across the wrap
            c_x = centre[cy, cx, 1] + (nx - cx) / cells
            d2 = ((yy - c_y) ** 2 + (xx - c_x) ** 2) / radius[cy, cx] ** 2
            dome = np.sqrt(np.clip(1.0 - d2, 0.0, None)) * (0.6 + 0.4 * tone[cy, cx])
            win = dome > height
            height = np.where(win, dome, height)
            shade = np.where(win, tone[cy, cx], shade)
    grain = value_noise(size, 32, seed + 1)
    height = np.clip(height * 0.9 + 0.1 * grain * (height > 0), 0, 1).astype(np.float32)
    dirt = np.array([0.20, 0.17, 0.14], np.float32)
    stone = np.array([0.62, 0.58, 0.52], np.float32)
    m = _smoothstep(0.0, 0.15, height)[..., None]
    albedo = dirt * (1 - m) + stone * (shade[..., None] * (0.85 + 0.3 * grain[..., None])) * m
    return np.clip(albedo, 0, 1).astype(np.float32), height


@dataclass
class BrickLayout:
    """Running-bond bricks on the unit square (u right, v up): rectangles (u0, v0, u1, v1) per brick."""

    rows: int
    columns: int
    mortar: float  #: mortar width as a fraction of the brick height
    rects: NDArray  #: (n, 4) float64


def brick_layout(rows: int = 8, columns: int = 4, mortar: float = 0.12) -> BrickLayout:
    bh, bw = 1.0 / rows, 1.0 / columns
    g = mortar * bh / 2
    rects = []
    for r in range(rows):
        offset = (r % 2) * bw / 2
        for c in range(-1, columns + 1):
            u0, u1 = c * bw + offset + g, (c + 1) * bw + offset - g
            u0, u1 = max(u0, 0.0), min(u1, 1.0)
            if u1 - u0 > g:
                rects.append((u0, r * bh + g, u1, (r + 1) * bh - g))
    return BrickLayout(rows, columns, mortar, np.array(rects))


def bricks(size: int = 512, *, rows: int = 8, columns: int = 4, mortar: float = 0.12,
           seed: int = 2) -> tuple[NDArray, NDArray]:
    """A tileable running-bond brick wall: bevelled bricks above recessed mortar."""
    rng = np.random.default_rng(seed)
    yy, xx = (np.mgrid[0:size, 0:size].astype(np.float32) + 0.5) / size
    v = 1.0 - yy  # v up
    row = np.floor(v * rows).astype(int)
    u = xx * columns + (row % 2) * 0.5
    col = np.floor(u).astype(int)
    fu, fv = u - col, v * rows - row
    edge = np.minimum(np.minimum(fu, 1 - fu) * rows / columns, np.minimum(fv, 1 - fv))  # in brick heights
    face = _smoothstep(mortar / 2, mortar / 2 + 0.12, edge)
    tone = rng.uniform(0.75, 1.0, (rows, columns + 1))[row % rows, col % (columns + 1)]
    grain = value_noise(size, 64, seed + 1)
    height = np.clip(0.15 + 0.75 * face + 0.1 * grain * face, 0, 1).astype(np.float32)
    brick = np.array([0.55, 0.24, 0.16], np.float32) * tone[..., None] * (0.85 + 0.3 * grain[..., None])
    mortar_c = np.array([0.62, 0.60, 0.56], np.float32) * (0.9 + 0.2 * grain[..., None])
    albedo = mortar_c * (1 - face[..., None]) + brick * face[..., None]
    return np.clip(albedo, 0, 1).astype(np.float32), height
