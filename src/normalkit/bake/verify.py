"""The bake check of docs/conventions.md ("Knowing that a bake is right"): rebuild the normal exactly as the
renderer would at random points of the low-poly surface (bilinear lookup, frame rule) and measure its angle
to the high-poly's true normal there."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from ..frame import perturb_normal
from ..mesh import Mesh
from .core import default_distances, merge_high, sample_surface, trace
from .raster import rasterize_uv
from .rays import HighPoly


@dataclass
class VerifyReport:
    points: int
    mean_deg: float
    p99_deg: float
    max_deg: float
    border_points: int  #: points whose bilinear lookup reads a texel outside every triangle (island borders)
    border_mean_deg: float
    border_p99_deg: float
    border_max_deg: float

    def to_dict(self) -> dict:
        return asdict(self)


def bilinear(texels: NDArray, u: NDArray, v: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """What a GPU's LINEAR, REPEAT sampler returns at (u, v): values (n, C) and the 4 texel (rows, cols)."""
    h, w = texels.shape[:2]
    x, y = u * w - 0.5, v * h - 0.5
    j0, i0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - j0)[:, None], (y - i0)[:, None]
    rows = np.stack([i0, i0, i0 + 1, i0 + 1], -1) % h
    cols = np.stack([j0, j0 + 1, j0, j0 + 1], -1) % w
    wts = np.concatenate([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy], axis=1)
    vals = np.einsum("nk,nkc->nc", wts, texels[rows, cols].astype(np.float64))
    return vals, rows, cols


def sample_points(low: Mesh, count: int, seed: int = 0) -> tuple[NDArray, NDArray]:
    """Uniform random points on the triangles that have UV area: (triangle, barycentrics)."""
    rng = np.random.default_rng(seed)
    p = low.positions[low.faces].astype(np.float64)
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    uv = low.uvs[0][low.faces].astype(np.float64)
    uv_area = np.abs((uv[:, 1, 0] - uv[:, 0, 0]) * (uv[:, 2, 1] - uv[:, 0, 1])
                     - (uv[:, 2, 0] - uv[:, 0, 0]) * (uv[:, 1, 1] - uv[:, 0, 1]))
    area = np.where(uv_area > 1e-14, area, 0.0)
    tri = rng.choice(len(area), size=count, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(count)), rng.random(count)
    return tri, np.stack([1 - r1, r1 * (1 - r2), r1 * r2], -1)


def verify_bake(normal_map: NDArray, high: Mesh | list[Mesh] | HighPoly, low: Mesh, *, points: int = 1_000_000,
                extrusion: float | None = None, max_distance: float | None = None, cage: Mesh | None = None,
                space: str = "tangent", frame: str = "mikktspace", seed: int = 0) -> VerifyReport:
    """Angular error of a baked map (H, W, 3) float in [-1, 1], Y+, as the renderer would show it.

    ``low`` must carry the tangents the map was baked with; the distances and cage must be those of the bake.
    """
    extrusion, max_distance = default_distances(low, extrusion, max_distance)
    hp = high if isinstance(high, HighPoly) else merge_high(high)
    tri, bary = sample_points(low, points, seed)
    s = sample_surface(low, tri, bary, extrusion=extrusion, max_distance=max_distance, cage=cage)
    truth = trace(hp, s, max_distance, {"outward": 0, "nearest": 0})[0]
    uv = np.einsum("ij,ijk->ik", bary, low.uvs[0][low.faces[tri]].astype(np.float64))
    m, rows, cols = bilinear(normal_map, uv[:, 0], uv[:, 1])
    shown = perturb_normal(s.vn, s.vt, s.w, m, frame=frame) if space == "tangent" else \
        m / np.linalg.norm(m, axis=1, keepdims=True)
    ang = np.degrees(np.arccos(np.clip(np.sum(shown * truth, axis=1), -1.0, 1.0)))
    h, w = normal_map.shape[:2]
    _, _, inside, _ = rasterize_uv(low.uvs[0], low.faces, w, h, dilate=0.0)
    border = ~inside[rows, cols].all(axis=1)
    b = ang[border] if border.any() else np.zeros(1)
    return VerifyReport(points, float(ang.mean()), float(np.percentile(ang, 99)), float(ang.max()), int(border.sum()),
                        float(b.mean()), float(np.percentile(b, 99)), float(b.max()))
