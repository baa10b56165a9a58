"""Whether the bake's rays could reach the high-poly at all (docs/conventions.md, "Knowing that a bake is right").

A ray leaves the low-poly point P from P + extrusion · n̂ (or from the cage) and looks inward down to
P - max_distance · n̂. High-poly surface that faces outward and lies above the ray's start, or below its end,
is never hit: the texels under it show whatever the rays found instead (a bolt taller than the extrusion bakes
as a hollow ring), and no miss is counted, because the rays did hit something. ``reach`` measures this on the
geometry itself, independent of the texture's size: points spread uniformly over the high-poly's area, each
projected onto the nearest low-poly point, where its height along that point's ray axis is compared with the
ray's span.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from ..mesh import Mesh
from .rays import HighPoly

POINTS = 200_000  #: high-poly surface points measured (deterministic: seeded)
FACING = 0.1  #: a point counts when its face normal leans outward along the ray axis at least this much
SHARE = 0.001  #: a share of the facing area below this is not worth a warning (0.1 %)


@dataclass
class Reach:
    points: int  #: high-poly points that face outward over the low-poly (the ones a normal map can show)
    above_share: float  #: of those, the share above the rays' start
    above_max: float  #: the greatest height above the low-poly among them (scene units)
    below_share: float  #: the share below the rays' end
    below_max: float  #: the greatest depth below the low-poly among them (scene units, positive)
    inside_rays: int = 0  #: rays whose first hit was a back face: they started inside the high-poly
    rays: int = 0  #: rays cast inward

    def to_dict(self) -> dict:
        return asdict(self)

    def warnings(self, *, extrusion: float, max_distance: float, cage: bool) -> list[str]:
        """What a user must change, with the option to change it (Python name and flag)."""
        out = []
        if self.above_share > SHARE:
            fix = ("push the cage out" if cage else
                   f"raise extrusion (--extrusion) to at least {_round_up(1.1 * self.above_max)}")
            out.append(f"{self.above_share:.1%} of the high-poly's outward-facing area lies above where the rays "
                       f"start (up to {self.above_max:.4g} above the low-poly; extrusion {extrusion:.4g}): no ray "
                       f"can see it and its texels show what lies under it; {fix}")
        if self.below_share > SHARE:
            out.append(f"{self.below_share:.1%} of the high-poly's outward-facing area lies deeper than the rays "
                       f"reach (down to {self.below_max:.4g} below the low-poly; max distance {max_distance:.4g}): "
                       f"raise max_distance (--max-distance) to at least {_round_up(1.1 * self.below_max)}")
        if self.rays and self.inside_rays > SHARE * self.rays:
            out.append(f"{self.inside_rays} ray(s) ({self.inside_rays / self.rays:.1%}) started inside the "
                       "high-poly (their first hit faces away from them): detail rises above the rays' start, or "
                       "the high-poly's faces point inward; "
                       + ("push the cage out" if cage else "raise extrusion (--extrusion)"))
        return out


def _round_up(x: float) -> str:
    """``x`` rounded up to two significant figures (a value to type)."""
    if x <= 0:
        return "0"
    e = 10.0 ** (np.floor(np.log10(x)) - 1)
    return f"{np.ceil(x / e) * e:.2g}"


def surface_points(positions: NDArray, faces: NDArray, count: int, seed: int = 0) -> tuple[NDArray, NDArray]:
    """``count`` points uniform over the triangles' area: (points (count, 3), their triangles (count,))."""
    p = positions[faces].astype(np.float64)
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    rng = np.random.default_rng(seed)
    tri = rng.choice(len(faces), size=count, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(count)), rng.random(count)
    b = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], -1)
    return np.einsum("nk,nkc->nc", b, p[tri]), tri


def reach(high: HighPoly, low: Mesh, *, extrusion: float, max_distance: float, cage: Mesh | None = None,
          points: int = POINTS, seed: int = 0) -> Reach:
    """Where the high-poly lies against the rays' span (see the module's text); ``low`` with its normals."""
    from .core import sample_surface

    if len(high.faces) == 0:
        return Reach(0, 0.0, 0.0, 0.0, 0.0)
    x, tri_h = surface_points(high.positions, high.faces, points, seed)
    low_bvh = HighPoly(low.positions, low.faces, None)
    tri, bary = low_bvh.nearest(x)
    s = sample_surface(low, tri, bary, extrusion=extrusion, max_distance=max_distance, cage=cage)
    axis = -s.direction.astype(np.float64)  # outward, the ray's axis at the nearest low-poly point
    d = x - s.p
    h = np.einsum("ij,ij->i", d, axis)
    lateral = np.linalg.norm(d - h[:, None] * axis, axis=1)
    start = np.einsum("ij,ij->i", s.origin.astype(np.float64) - s.p, axis)
    end = start - s.length.astype(np.float64)
    facing = np.einsum("ij,ij->i", high.face_normals[tri_h].astype(np.float64), axis) > FACING
    # over the low-poly, not beside its border (a point far to the side of an open low-poly is not under it)
    over = lateral <= 0.5 * np.abs(h) + 1e-4 * high.scale
    keep = facing & over
    n = int(keep.sum())
    if n == 0:
        return Reach(0, 0.0, 0.0, 0.0, 0.0)
    hk, sk, ek = h[keep], start[keep], end[keep]
    eps = 1e-6 * high.scale
    above, below = hk > sk + eps, hk < ek - eps
    return Reach(n, float(above.mean()), float(max(hk.max(), 0.0)), float(below.mean()),
                 abs(float(min(hk.min(), 0.0))))
