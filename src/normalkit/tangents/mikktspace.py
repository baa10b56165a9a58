"""MikkTSpace tangents, matching the reference mikktspace.c (the rules: tests/twins/mikk.py, the twin of the compiled
kernel in native/kernels.cpp).

The interface is the reference's: unindexed face corners in, one tangent and sign per corner out.
Feed it what the renderer and baker agree on (docs/conventions.md): for glTF UVs, v' = 1 - v, and keep the sign.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from .weld import weld


def mikktspace_corners(
    positions: NDArray,
    normals: NDArray,
    uvs: NDArray,
    face_sizes: NDArray | None = None,
    *,
    angular_threshold: float = 180.0,
) -> tuple[NDArray, int]:
    """Tangents of face corners, as ``genTangSpace`` computes them.

    Parameters
    ----------
    positions, normals : (c, 3) float32, one row per face corner, faces one after another
    uvs : (c, 2) float32, in MikkTSpace's own convention (for glTF data pass (u, 1 - v))
    face_sizes : (F,) int of 3 (triangles) or 4 (quads, split as the reference splits them);
        None means all triangles
    angular_threshold : float
        Degrees; 180 is ``genTangSpaceDefault``.

    Returns
    -------
    tangents : (c, 4) float32, xyz unit (or the reference's default (1, 0, 0)), w = +1 or -1
    degenerate : number of degenerate triangles
    """
    p = np.ascontiguousarray(positions, np.float32)
    n = np.ascontiguousarray(normals, np.float32)
    t = np.ascontiguousarray(uvs, np.float32)
    c = len(p)
    if p.shape != (c, 3) or n.shape != (c, 3) or t.shape != (c, 2):
        raise NormalkitError(f"corners: expected (c, 3), (c, 3), (c, 2); got {p.shape}, {n.shape}, {t.shape}")
    return _run(p, n, t, np.arange(c, dtype=np.int64), face_sizes, angular_threshold)


def mikktspace_indexed(positions: NDArray, normals: NDArray, uvs: NDArray, faces: NDArray, *,
                       angular_threshold: float = 180.0) -> tuple[NDArray, int]:
    """The same, for an indexed triangle mesh: vertex arrays (n, 3), (n, 3), (n, 2) and faces (m, 3).

    Returns tangents (3m, 4) for the face corners, row 3i + k for corner k of face i. Corners of one
    vertex are equal, so only the vertices are welded: the result equals that of
    :func:`mikktspace_corners` on the unindexed corners.
    """
    f = np.ascontiguousarray(faces, np.int64).reshape(-1)
    return _run(np.ascontiguousarray(positions, np.float32), np.ascontiguousarray(normals, np.float32),
                np.ascontiguousarray(uvs, np.float32), f, None, angular_threshold)


def _run(p: NDArray, n: NDArray, t: NDArray, row: NDArray, face_sizes: NDArray | None,
         angular_threshold: float) -> tuple[NDArray, int]:
    from .._native import mikktspace as mikktspace_kernel  # native/kernels.cpp (twin: tests/twins/mikk.py)

    c = len(row)
    sizes = np.full(c // 3, 3, np.int64) if face_sizes is None else np.asarray(face_sizes, np.int64)
    if face_sizes is None and c % 3:
        raise NormalkitError(f"corners: {c} corners is not a whole number of triangles")
    if len(sizes) and (sizes.min() < 3 or sizes.max() > 4):
        raise NormalkitError("face_sizes: MikkTSpace takes triangles and quads only (3 or 4 corners)")
    if int(sizes.sum()) != c:
        raise NormalkitError(f"face_sizes: add up to {int(sizes.sum())} corners, got {c}")
    if c == 0:
        return np.zeros((0, 4), np.float32), 0
    start = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    thr = np.float32(math.cos(math.radians(np.float32(angular_threshold))))
    # the reference's weld: one number per distinct (P, N, UV) row; rows no corner reads are harmless
    wid_rows, first = weld(np.concatenate([p, n, t], axis=1))
    tang = np.empty((c, 3), np.float32)
    orient = np.empty(c, np.bool_)
    degenerate = mikktspace_kernel(p, n, t, np.ascontiguousarray(row, np.int64), start, sizes, float(thr),
                                   np.ascontiguousarray(wid_rows[row], np.int64), first, tang, orient)
    out = np.empty((c, 4), np.float32)
    out[:, :3] = tang
    out[:, 3] = np.where(orient, 1.0, -1.0)
    return out, int(degenerate)
