"""Twin of native/kernels.cpp's Lengyel tangents (was normalkit.tangents.lengyel's numba kernel)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _lengyel_kernel(p, n, uv, faces, out):  # pragma: no cover - compiled
    nv = p.shape[0]
    tacc = np.zeros((nv, 3))
    bacc = np.zeros((nv, 3))
    for f in range(faces.shape[0]):
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        x1 = np.float64(uv[i1, 0]) - uv[i0, 0]
        x2 = np.float64(uv[i2, 0]) - uv[i0, 0]
        y1 = -(np.float64(uv[i1, 1]) - uv[i0, 1])  # differences of v' = 1 - v (conventions.mikktspace_uv)
        y2 = -(np.float64(uv[i2, 1]) - uv[i0, 1])
        det = x1 * y2 - x2 * y1
        if abs(det) < 1e-20:
            continue
        r = 1.0 / det
        for k in range(3):
            e1 = np.float64(p[i1, k]) - p[i0, k]
            e2 = np.float64(p[i2, k]) - p[i0, k]
            t = (e1 * y2 - e2 * y1) * r
            b = (e2 * x1 - e1 * x2) * r
            tacc[i0, k] += t
            tacc[i1, k] += t
            tacc[i2, k] += t
            bacc[i0, k] += b
            bacc[i1, k] += b
            bacc[i2, k] += b
    for v in range(nv):
        nx, ny, nz = np.float64(n[v, 0]), np.float64(n[v, 1]), np.float64(n[v, 2])
        tx, ty, tz = tacc[v, 0], tacc[v, 1], tacc[v, 2]
        d = tx * nx + ty * ny + tz * nz
        ox, oy, oz = tx - d * nx, ty - d * ny, tz - d * nz  # Gram-Schmidt
        length = np.sqrt(ox * ox + oy * oy + oz * oz)
        if length < 1e-20:  # nothing arrived: any direction perpendicular to n
            ax, ay, az = (1.0, 0.0, 0.0) if abs(nx) < 0.9 else (0.0, 1.0, 0.0)
            d = ax * nx + ay * ny + az * nz
            ox, oy, oz = ax - d * nx, ay - d * ny, az - d * nz
            length = np.sqrt(ox * ox + oy * oy + oz * oz)
        out[v, 0] = ox / length
        out[v, 1] = oy / length
        out[v, 2] = oz / length
        bx, by, bz = bacc[v, 0], bacc[v, 1], bacc[v, 2]
        cx, cy, cz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx
        out[v, 3] = -1.0 if cx * nx + cy * ny + cz * nz < 0 else 1.0
