"""Twins of native/kernels.cpp's bake kernels (were normalkit.bake._kernels; numba): the arithmetic, in order."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def surface_kernel(pos, nrm, tan, faces, cage, tri, bary, extrusion, max_distance,
                   p, vn, vt, w, origin, direction, length):  # pragma: no cover
    """Interpolate the low-poly like the vertex stage (vN, vT unnormalised) and set up each sample's ray."""
    use_cage = cage.shape[0] > 0
    for q in range(tri.shape[0]):
        f = tri[q]
        ww = 0.0
        for k in range(3):
            p[q, k] = 0.0
            vn[q, k] = 0.0
            vt[q, k] = 0.0
        cx = cy = cz = 0.0
        for c in range(3):
            v = faces[f, c]
            b = bary[q, c]
            for k in range(3):
                p[q, k] += b * pos[v, k]
                vn[q, k] += b * nrm[v, k]
                vt[q, k] += b * tan[v, k]
            ww += b * tan[v, 3]
            if use_cage:
                cx += b * cage[v, 0]
                cy += b * cage[v, 1]
                cz += b * cage[v, 2]
        w[q] = ww
        if use_cage:
            dx, dy, dz = p[q, 0] - cx, p[q, 1] - cy, p[q, 2] - cz
            d = np.sqrt(dx * dx + dy * dy + dz * dz)
            inv = 1.0 / max(d, 1e-30)
            origin[q, 0], origin[q, 1], origin[q, 2] = cx, cy, cz
            direction[q, 0], direction[q, 1], direction[q, 2] = dx * inv, dy * inv, dz * inv
            length[q] = d + max_distance
        else:
            ln = np.sqrt(vn[q, 0] ** 2 + vn[q, 1] ** 2 + vn[q, 2] ** 2)
            inv = 1.0 / max(ln, 1e-30)
            for k in range(3):
                origin[q, k] = p[q, k] + extrusion * vn[q, k] * inv
                direction[q, k] = -vn[q, k] * inv
            length[q] = extrusion + max_distance


@numba.njit(cache=True, nogil=True)
def normal_at_kernel(normals, faces, tri, u, v, out):  # pragma: no cover
    """Unit interpolated high-poly normals at Embree's hits (barycentrics 1-u-v, u, v); skips misses."""
    for q in range(tri.shape[0]):
        f = tri[q]
        if f < 0:
            continue
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        b0 = 1.0 - u[q] - v[q]
        x = b0 * normals[a, 0] + u[q] * normals[b, 0] + v[q] * normals[c, 0]
        y = b0 * normals[a, 1] + u[q] * normals[b, 1] + v[q] * normals[c, 1]
        z = b0 * normals[a, 2] + u[q] * normals[b, 2] + v[q] * normals[c, 2]
        inv = 1.0 / np.sqrt(x * x + y * y + z * z)
        out[q, 0], out[q, 1], out[q, 2] = x * inv, y * inv, z * inv


@numba.njit(cache=True, nogil=True)
def to_tangent_kernel(vn, vt, w, nh, orthonormal, out):  # pragma: no cover
    """normalkit.frame.to_tangent_space, fused: m = [T B N]^-1 n_high by Cramer's rule, normalised."""
    for q in range(vn.shape[0]):
        nx, ny, nz = vn[q, 0], vn[q, 1], vn[q, 2]
        tx, ty, tz = vt[q, 0], vt[q, 1], vt[q, 2]
        if orthonormal:
            inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
            nx, ny, nz = nx * inv, ny * inv, nz * inv
            d = tx * nx + ty * ny + tz * nz
            tx, ty, tz = tx - d * nx, ty - d * ny, tz - d * nz
            inv = 1.0 / np.sqrt(tx * tx + ty * ty + tz * tz)
            tx, ty, tz = tx * inv, ty * inv, tz * inv
        s = w[q]
        bx, by, bz = s * (ny * tz - nz * ty), s * (nz * tx - nx * tz), s * (nx * ty - ny * tx)
        bnx, bny, bnz = by * nz - bz * ny, bz * nx - bx * nz, bx * ny - by * nx
        ntx, nty, ntz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        tbx, tby, tbz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx
        det = tx * bnx + ty * bny + tz * bnz
        hx, hy, hz = nh[q, 0], nh[q, 1], nh[q, 2]
        m0 = (bnx * hx + bny * hy + bnz * hz) / det
        m1 = (ntx * hx + nty * hy + ntz * hz) / det
        m2 = (tbx * hx + tby * hy + tbz * hz) / det
        inv = 1.0 / np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        out[q, 0], out[q, 1], out[q, 2] = m0 * inv, m1 * inv, m2 * inv


@numba.njit(cache=True, nogil=True)
def normalize_kernel(acc, covered, out):  # pragma: no cover
    """out = acc / |acc| where covered and |acc| > 0 (float64 sums into float32; the bits of NumPy's
    ``acc / np.linalg.norm(acc, axis=-1)``: the squares summed in order, one sqrt, one division)."""
    for q in range(acc.shape[0]):
        if not covered[q]:
            continue
        x, y, z = acc[q, 0], acc[q, 1], acc[q, 2]
        ln = np.sqrt(x * x + y * y + z * z)
        if ln > 0:
            out[q, 0], out[q, 1], out[q, 2] = x / ln, y / ln, z / ln


@numba.njit(cache=True, nogil=True)
def hit_values_kernel(pos, faces, curvature, tri, bary, p, direction, height, curv):  # pragma: no cover
    """At each sample's high-poly hit (triangle, barycentrics): the signed height along -direction from the
    low-poly point p (when ``height`` has rows) and the interpolated vertex curvature (when ``curv`` has)."""
    want_h, want_c = height.shape[0] > 0, curv.shape[0] > 0
    for q in range(tri.shape[0]):
        f = tri[q]
        if want_h:
            acc = 0.0
            for k in range(3):
                x = bary[q, 0] * pos[faces[f, 0], k] + bary[q, 1] * pos[faces[f, 1], k] + \
                    bary[q, 2] * pos[faces[f, 2], k]
                acc += (x - p[q, k]) * -direction[q, k]
            height[q] = acc
        if want_c:
            curv[q] = (bary[q, 0] * curvature[faces[f, 0]] + bary[q, 1] * curvature[faces[f, 1]]
                       + bary[q, 2] * curvature[faces[f, 2]])


@numba.njit(cache=True, nogil=True)
def scatter_add_kernel(acc, idx, values):  # pragma: no cover
    """acc[idx] += values, rows of C channels (idx has no repeats within a call)."""
    for q in range(idx.shape[0]):
        r = idx[q]
        for c in range(values.shape[1]):
            acc[r, c] += values[q, c]


@numba.njit(cache=True, nogil=True)
def mean_kernel(acc, count, covered, out):  # pragma: no cover
    """out = acc / count where covered (the mean of a texel's samples, float64 sums into float32)."""
    for q in range(acc.shape[0]):
        if covered[q]:
            for c in range(acc.shape[1]):
                out[q, c] = acc[q, c] / count[q]
