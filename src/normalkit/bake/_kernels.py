"""Fused per-sample kernels of the bake, compiled with the package (native/kernels.cpp; their twins, the numba
kernels they replaced, are tests/twins/bake_kernels.py). Each holds no GIL, so two chunks run on two cores; the
arrays are passed in the types the kernels read (a no-op for the bake's own arrays)."""

from __future__ import annotations

import numpy as np

from .. import _native


def _c(a, dtype) -> np.ndarray:
    return np.ascontiguousarray(a, dtype)


def surface_kernel(pos, nrm, tan, faces, cage, tri, bary, extrusion, max_distance, p, vn, vt, w, origin, direction,
                   length) -> None:
    """Interpolate the low-poly like the vertex stage (vN, vT unnormalised) and set up each sample's ray."""
    _native.bake_surface(_c(pos, np.float32), _c(nrm, np.float32), _c(tan, np.float32), _c(faces, np.int32),
                         _c(cage, np.float32).reshape(-1, 3), _c(tri, np.int64), _c(bary, np.float64), float(extrusion),
                         float(max_distance), p, vn, vt, w, origin, direction, length)


def normal_at_kernel(normals, faces, tri, u, v, out) -> None:
    """Unit interpolated high-poly normals at Embree's hits (barycentrics 1-u-v, u, v); skips misses."""
    _native.bake_normal_at(_c(normals, np.float32), _c(faces, np.int32), _c(tri, np.int64), _c(u, np.float64),
                           _c(v, np.float64), out)


def to_tangent_kernel(vn, vt, w, nh, orthonormal, out) -> None:
    """normalkit.frame.to_tangent_space, fused: m = [T B N]^-1 n_high by Cramer's rule, normalised."""
    _native.bake_to_tangent(_c(vn, np.float64), _c(vt, np.float64), _c(w, np.float64), _c(nh, np.float64),
                            bool(orthonormal), out)


def normalize_kernel(acc, covered, out) -> None:
    """out = acc / |acc| where covered and |acc| > 0 (float64 sums into float32)."""
    _native.bake_normalize(_c(acc, np.float64), _c(covered, np.bool_), out)


def hit_values_kernel(pos, faces, curvature, tri, bary, p, direction, height, curv) -> None:
    """At each sample's high-poly hit: the signed height along -direction from the low-poly point p (when
    ``height`` has rows) and the interpolated vertex curvature (when ``curv`` has)."""
    _native.bake_hit_values(_c(pos, np.float32), _c(faces, np.int32), _c(curvature, np.float64), _c(tri, np.int64),
                            _c(bary, np.float64), _c(p, np.float64), _c(direction, np.float32), height, curv)


def scatter_add_kernel(acc, idx, values) -> None:
    """acc[idx] += values, rows of C channels (idx has no repeats within a call)."""
    _native.bake_scatter_add(acc, _c(idx, np.int64), _c(values, np.float64))


def mean_kernel(acc, count, covered, out) -> None:
    """out = acc / count where covered (the mean of a texel's samples, float64 sums into float32)."""
    _native.bake_mean(_c(acc, np.float64), _c(count, np.int32), _c(covered, np.bool_), out)
