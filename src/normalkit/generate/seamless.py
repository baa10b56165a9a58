"""Whether an image tiles, and making one tile: what ``--edges wrap`` needs of a photo.

A texture tiles when its opposite edges continue each other: the difference across the wrap seam (last column
to first, last row to first) is like the difference between any two neighbouring texels. :func:`seam_ratio` is
the one over the other; a photo that was not made to tile is several times above 1.

:func:`make_seamless` blends the height with its copies shifted by half the image in x, in y and in both, with
weights ``w_x w_y``, ``(1 - w_x) w_y``, ``w_x (1 - w_y)``, ``(1 - w_x)(1 - w_y)`` (``w`` a triangle: 0 at the
image's edges, 1 at its middle). The weights sum to 1, and each copy's weight is 0 on its own seams (a copy shifted
in x has its seam down the middle column, where ``1 - w_x`` is 0), so no seam shows and the result wraps: at the
edges only the shifted copies remain, whose content there is the image's middle, continuous across the wrap. The
middle keeps the image as it is; the blend is a cross-fade (features near the edges appear twice, faded).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..tiling import NOT_TILING, seam_ratio  # the one rule for "does it tile", shared with check

__all__ = ["NOT_TILING", "make_seamless", "seam_ratio"]


def _triangle(n: int) -> NDArray:
    """0 at index 0, 1 at n/2, back towards 0 at n - 1 (periodic: index n would be 0 again)."""
    return 1.0 - np.abs(2.0 * np.arange(n) / n - 1.0)


def make_seamless(height: NDArray) -> NDArray:
    """The height blended with its half-shifted copies so that it tiles (module doc); float32."""
    h = np.asarray(height, np.float64)
    rows, cols = h.shape
    wy = _triangle(rows)[:, None]
    wx = _triangle(cols)[None, :]
    sx = np.roll(h, cols // 2, axis=1)
    sy = np.roll(h, rows // 2, axis=0)
    sxy = np.roll(sx, rows // 2, axis=0)
    out = wx * wy * h + (1 - wx) * wy * sx + wx * (1 - wy) * sy + (1 - wx) * (1 - wy) * sxy
    return out.astype(np.float32)
