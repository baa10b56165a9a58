"""Lengyel's tangents: the lecture's listing (Foundations of Game Engine Development 2, listing 7.4).

Per triangle, solve [e1 e2] = [t b] [[x1 x2], [y1 y2]] for the directions t = dP/du and b = dP/dv'
(v' = 1 - v, the tangent-space V toward the image top), add them to the triangle's three vertices,
then per vertex orthogonalise t against the normal (Gram-Schmidt) and take the handedness
w = sign(dot(cross(t, b), n)). Triangles whose UVs have no area add nothing (never NaN). Vertices that
received nothing get a unit tangent perpendicular to the normal and w = +1. Compiled (native/kernels.cpp; its
twin, the numba kernel it replaced, is tests/twins/lengyel.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def lengyel_tangents(positions: NDArray, normals: NDArray, uvs: NDArray, faces: NDArray) -> NDArray:
    """Per-vertex tangents (n, 4) float32 of an indexed triangle mesh (UVs in glTF convention)."""
    from .._native import lengyel

    out = np.empty((len(positions), 4), np.float32)
    lengyel(np.ascontiguousarray(positions, np.float32), np.ascontiguousarray(normals, np.float32),
                    np.ascontiguousarray(uvs, np.float32), np.ascontiguousarray(faces, np.int64), out)
    return out
