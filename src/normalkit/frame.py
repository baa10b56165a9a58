"""The per-pixel tangent frame in NumPy: the same rule as ``render/shaders/frame.glsl`` (docs/conventions.md).

The renderer applies it on the GPU, the baker applies its exact inverse, and the tests check that the
GPU's normal AOV equals :func:`perturb_normal` on the same interpolated inputs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .catalog import FRAMES
from .errors import NormalkitError


def tangent_frame(vn: NDArray, vt: NDArray, w: NDArray, *,
                  frame: str = "mikktspace") -> tuple[NDArray, NDArray, NDArray]:
    """(T, B, N) per pixel from interpolated vN (..., 3), vT (..., 3) and w (...,).

    ``mikktspace``: T = vT, N = vN unnormalised, B = w cross(vN, vT).
    ``orthonormal``: N = normalize(vN), T = normalize(vT - (vT.N) N), B = w cross(N, T).
    """
    vn = np.asarray(vn, np.float64)
    vt = np.asarray(vt, np.float64)
    w = np.asarray(w, np.float64)[..., None]
    if frame == "mikktspace":
        return vt, w * np.cross(vn, vt), vn
    if frame == "orthonormal":
        n = vn / np.linalg.norm(vn, axis=-1, keepdims=True)
        t = vt - np.sum(vt * n, axis=-1, keepdims=True) * n
        t /= np.linalg.norm(t, axis=-1, keepdims=True)
        return t, w * np.cross(n, t), n
    raise NormalkitError(f"frame: expected one of {', '.join(FRAMES)}, got {frame!r}")


def perturb_normal(vn: NDArray, vt: NDArray, w: NDArray, m: NDArray, *, frame: str = "mikktspace") -> NDArray:
    """World normal n = normalize(m.x T + m.y B + m.z N) for tangent-space samples m (..., 3)."""
    t, b, n = tangent_frame(vn, vt, w, frame=frame)
    m = np.asarray(m, np.float64)
    out = m[..., 0:1] * t + m[..., 1:2] * b + m[..., 2:3] * n
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def to_tangent_space(vn: NDArray, vt: NDArray, w: NDArray, n_world: NDArray, *, frame: str = "mikktspace") -> NDArray:
    """The exact inverse of :func:`perturb_normal`: the unit m whose perturbed normal is ``n_world``.

    Solves [T B N] m = n_world (the frame need not be orthonormal under the MikkTSpace rule), then
    normalises m; perturb_normal(vn, vt, w, result) returns n_world again.
    """
    t, b, n = tangent_frame(vn, vt, w, frame=frame)
    x = np.asarray(n_world, np.float64)
    # [T B N]^-1 x by Cramer's rule: rows cross(B, N), cross(N, T), cross(T, B) over det = T . (B x N)
    bn, nt, tb = np.cross(b, n), np.cross(n, t), np.cross(t, b)
    det = np.sum(t * bn, axis=-1, keepdims=True)
    m = np.stack([np.sum(bn * x, -1), np.sum(nt * x, -1), np.sum(tb * x, -1)], axis=-1) / det
    return m / np.linalg.norm(m, axis=-1, keepdims=True)
