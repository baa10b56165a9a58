"""Twins of native/kernels.cpp's hemisphere and curvature kernels (were normalkit.bake.maps' numba kernels)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _mix(x):  # pragma: no cover - a 32-bit integer hash (lowbias32, Wellons)
    x = x & 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    x ^= x >> 16
    return x


@numba.njit(cache=True, nogil=True)
def _radical_inverse(i):  # pragma: no cover - van der Corput, base 2
    r = 0.0
    f = 0.5
    while i > 0:
        if i & 1:
            r += f
        i >>= 1
        f *= 0.5
    return r


@numba.njit(cache=True, nogil=True)
def hemisphere_kernel(points, normals, geo, seeds, rays, sign, offset, origins, directions):  # pragma: no cover
    """Cosine-weighted rays about ``sign * normal`` from each point, moved ``offset`` off the surface along the
    geometric normal ``geo`` (turned to the side of the rays). A Hammersley set of ``rays`` points, rotated per
    sample by its seed (Cranley-Patterson), mapped to the disk and lifted (Malley's method); the frame about the
    normal is Duff et al. 2017's."""
    for q in range(points.shape[0]):
        nx, ny, nz = sign * normals[q, 0], sign * normals[q, 1], sign * normals[q, 2]
        gx, gy, gz = geo[q, 0], geo[q, 1], geo[q, 2]
        if gx * nx + gy * ny + gz * nz < 0:
            gx, gy, gz = -gx, -gy, -gz
        s = 1.0 if nz >= 0 else -1.0
        a = -1.0 / (s + nz)
        b = nx * ny * a
        t1x, t1y, t1z = 1.0 + s * nx * nx * a, s * b, -s * nx
        t2x, t2y, t2z = b, s + ny * ny * a, -ny
        h = _mix(seeds[q] ^ (seeds[q] >> 32))
        r1 = (h & 0xFFFF) / 65536.0
        r2 = (_mix(h + 0x9E3779B9) & 0xFFFF) / 65536.0
        ox, oy, oz = points[q, 0] + offset * gx, points[q, 1] + offset * gy, points[q, 2] + offset * gz
        for r in range(rays):
            u1 = (r + 0.5) / rays + r1
            u1 -= np.floor(u1)
            u2 = _radical_inverse(r) + r2
            u2 -= np.floor(u2)
            rad = np.sqrt(u1)
            phi = 2.0 * np.pi * u2
            lx, ly, lz = rad * np.cos(phi), rad * np.sin(phi), np.sqrt(max(0.0, 1.0 - u1))
            k = q * rays + r
            origins[k, 0], origins[k, 1], origins[k, 2] = ox, oy, oz
            directions[k, 0] = lx * t1x + ly * t2x + lz * nx
            directions[k, 1] = lx * t1y + ly * t2y + lz * ny
            directions[k, 2] = lx * t1z + ly * t2z + lz * nz


@numba.njit(cache=True, nogil=True)
def occlusion_kernel(hit, directions, normals, rays, ao, bent):  # pragma: no cover
    """Per sample: the unoccluded share of its rays and their mean direction (the normal where none leave)."""
    for q in range(ao.shape[0]):
        free = 0
        bx = by = bz = 0.0
        for r in range(rays):
            k = q * rays + r
            if hit[k] < 0:
                free += 1
                bx += directions[k, 0]
                by += directions[k, 1]
                bz += directions[k, 2]
        ao[q] = free / rays
        ln = np.sqrt(bx * bx + by * by + bz * bz)
        if free == 0 or ln == 0.0:
            bent[q, 0], bent[q, 1], bent[q, 2] = normals[q, 0], normals[q, 1], normals[q, 2]
        else:
            bent[q, 0], bent[q, 1], bent[q, 2] = bx / ln, by / ln, bz / ln


@numba.njit(cache=True, nogil=True)
def distance_kernel(hit, tfar, rays, cap, out):  # pragma: no cover
    """Per sample: the mean of min(distance, cap) over its rays (a miss counts as cap), over cap."""
    for q in range(out.shape[0]):
        acc = 0.0
        for r in range(rays):
            k = q * rays + r
            acc += min(tfar[k], cap) if hit[k] >= 0 else cap
        out[q] = acc / (rays * cap)


@numba.njit(cache=True, nogil=True)
def _curvature_sums(pos, nrm, faces, sums):  # pragma: no cover
    """Per vertex, the normal equations of a least-squares fit of the normal curvature along each edge,
    k(e) = (n_j - n_i).e / |e|^2, to the shape operator's quadratic form a u^2 + 2 b u v + c v^2 (u, v: the
    edge's direction in the tangent plane, in Duff et al.'s frame about n_i). Rusinkiewicz 2004's idea on the
    1-ring, exact on a sphere. Edges are visited per triangle corner (an inner edge twice, once from each of its
    triangles: the same weight for all). ``sums`` rows: the 6 entries of the symmetric 3x3, the 3 of the right
    side, the sum of k and the count."""
    for f in range(faces.shape[0]):
        for corner in range(6):
            i = faces[f, corner % 3]
            j = faces[f, (corner % 3 + 1 + corner // 3) % 3]
            ex, ey, ez = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2]
            l2 = ex * ex + ey * ey + ez * ez
            if l2 == 0.0:
                continue
            k = ((nrm[j, 0] - nrm[i, 0]) * ex + (nrm[j, 1] - nrm[i, 1]) * ey + (nrm[j, 2] - nrm[i, 2]) * ez) / l2
            nx, ny, nz = nrm[i, 0], nrm[i, 1], nrm[i, 2]
            s = 1.0 if nz >= 0 else -1.0
            a = -1.0 / (s + nz)
            b = nx * ny * a
            u = ex * (1.0 + s * nx * nx * a) + ey * (s * b) + ez * (-s * nx)
            v = ex * b + ey * (s + ny * ny * a) + ez * (-ny)
            ln = u * u + v * v
            if ln == 0.0:
                continue
            uu, uv, vv = u * u / ln, 2.0 * u * v / ln, v * v / ln
            r = sums[i]
            r[0] += uu * uu
            r[1] += uu * uv
            r[2] += uu * vv
            r[3] += uv * uv
            r[4] += uv * vv
            r[5] += vv * vv
            r[6] += uu * k
            r[7] += uv * k
            r[8] += vv * k
            r[9] += k
            r[10] += 1.0


@numba.njit(cache=True, nogil=True)
def _curvature_solve(first, second, out):  # pragma: no cover
    """H = (a + c) / 2 per vertex from the two halves' sums (Cramer's rule; the mean normal curvature where
    too few directions were seen to fit)."""
    for i in range(out.shape[0]):
        r = first[i] + second[i]
        cnt = r[10]
        if cnt == 0:
            out[i] = 0.0
            continue
        m00, m01, m02, m11, m12, m22 = r[0], r[1], r[2], r[3], r[4], r[5]
        r0, r1, r2 = r[6], r[7], r[8]
        det = m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m02) + m02 * (m01 * m12 - m11 * m02)
        if abs(det) < 1e-9 * cnt ** 3:
            out[i] = r[9] / cnt
            continue
        xa = (r0 * (m11 * m22 - m12 * m12) - m01 * (r1 * m22 - m12 * r2) + m02 * (r1 * m12 - m11 * r2)) / det
        xc = (m00 * (m11 * r2 - r1 * m12) - m01 * (m01 * r2 - r1 * m02) + r0 * (m01 * m12 - m11 * m02)) / det
        out[i] = 0.5 * (xa + xc)


