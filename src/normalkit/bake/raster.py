"""UV-space rasterisation of a low-poly mesh (compiled: native/kernels.cpp; twin: tests/twins/bake_raster.py).

Texel (row i, column j) has its centre at u = (j + 0.5) / W, v = (i + 0.5) / H (glTF: v down = image
rows). A texel whose centre lies in a triangle gets that triangle and the centre's barycentrics
("inside"). Conservative coverage: a texel whose centre is outside every triangle but within ``dilate``
texels of one gets the nearest such triangle with *extrapolated* barycentrics, the linear continuation of
the surface. Those are the texels a bilinear lookup near an island border reads, so they must hold real
values, not padding.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

MAX_TILES = 16  #: a triangle reaching more UV tiles than this is drawn in its centroid's tile only


def rasterize_uv(uv: NDArray, faces: NDArray, width: int, height: int, *, dilate: float = 1.0,
                 offset: tuple[float, float] = (0.0, 0.0)) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Rasterise triangles in UV space.

    Returns ``tri`` (H, W) int32 (-1: not covered), ``bary`` (H, W, 3) float64, ``inside`` (H, W) bool
    (the texel centre lies in its triangle) and ``overlap`` (H, W) bool (two triangles cover the centre).
    ``offset`` (texels) moves the sample point inside each texel, for supersampling.
    """
    tri = np.full((height, width), -1, np.int32)
    bary = np.zeros((height, width, 3))
    dist2 = np.full((height, width), np.inf)
    count = np.zeros((height, width), np.int32)
    from .._native import rasterize

    rasterize(np.ascontiguousarray(uv, np.float64), np.ascontiguousarray(faces, np.int64), width, height,
               float(offset[0]), float(offset[1]), float(dilate), tri, bary, dist2, count)
    return tri, bary, dist2 == 0.0, count > 1
