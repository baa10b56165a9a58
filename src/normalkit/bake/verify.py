"""The bake check of docs/conventions.md ("Knowing that a bake is right"): rebuild the normal exactly as the
renderer would at random points of the low-poly surface (bilinear lookup, frame rule) and measure its angle
to the high-poly's true normal there."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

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
    #: the worst texels: [{"texel": [column, row] (row 0 at the image's top), "uv": [u, v], "mean_deg", "points"}]
    worst: list[dict] = field(default_factory=list)
    #: (H, W) float32: the mean angular error of the points whose nearest texel each is, in degrees; NaN where
    #: no point fell (write_error_image shows it)
    error: NDArray | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("error")
        return d


WORST = 5  #: texels named in ``VerifyReport.worst``
ERROR_SCALE = 10.0  #: degrees that an error image shows at full brightness


def error_texels(ang: NDArray, uv: NDArray, shape: tuple[int, int], count: int = WORST) -> tuple[NDArray, list[dict]]:
    """Per texel, the mean error of the points whose nearest texel it is (NaN where none fell), and the
    ``count`` texels with the largest mean."""
    h, w = shape
    col = np.floor(uv[:, 0] * w).astype(np.int64) % w
    row = np.floor(uv[:, 1] * h).astype(np.int64) % h
    flat = row * w + col
    n = np.bincount(flat, minlength=h * w)
    total = np.bincount(flat, weights=ang, minlength=h * w)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
    order = np.argsort(np.where(n > 0, -mean, np.inf), kind="stable")[:count]
    worst = [{"texel": [int(k % w), int(k // w)], "uv": [round((k % w + 0.5) / w, 6), round((k // w + 0.5) / h, 6)],
              "mean_deg": round(float(mean[k]), 4), "points": int(n[k])} for k in order if n[k] > 0]
    return mean.reshape(h, w).astype(np.float32), worst


def error_image(error: NDArray, scale: float = ERROR_SCALE) -> NDArray:
    """An 8-bit RGB heat image of an error map in degrees: black 0, through red and yellow to white at
    ``scale`` and above; texels no point fell in are dark blue."""
    t = np.clip(np.nan_to_num(error, nan=0.0) / scale, 0.0, 1.0)
    stops = np.array([[0, 0, 0], [0.8, 0.05, 0.05], [1, 0.85, 0.1], [1, 1, 1]])
    x = t * (len(stops) - 1)
    i = np.minimum(x.astype(np.int64), len(stops) - 2)
    f = (x - i)[..., None]
    rgb = stops[i] * (1 - f) + stops[i + 1] * f
    rgb[np.isnan(error)] = (0.0, 0.0, 0.25)
    return np.round(rgb * 255).astype(np.uint8)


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
    The report names the worst texels and holds the per-texel error (``error``; :func:`error_image` draws it).
    The truth is what the bake's rays see: detail they cannot reach is the bake's own warning
    (:mod:`normalkit.bake.reach`), not an error measured here.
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
    error, worst = error_texels(ang, uv, (h, w))
    return VerifyReport(points, float(ang.mean()), float(np.percentile(ang, 99)), float(ang.max()), int(border.sum()),
                        float(b.mean()), float(np.percentile(b, 99)), float(b.max()), worst, error)
