"""The baker's other maps: what one set of ray hits on the high-poly gives besides its normal.

Every map here starts from the same place as the normal bake: per texel sample, the high-poly point ``x`` the
bake's ray found (or its nearest point), with the high-poly's interpolated normal ``n`` there.

- ``ao``: ambient occlusion, the cosine-weighted share of the hemisphere about ``n`` from which rays of length
  ``ao_distance`` leave ``x`` without hitting the high-poly (1 = open sky; the integral (1/pi) * V cos over the
  hemisphere). Rays are stratified per texel and seeded by the texel, so a map is the same bytes every run.
- ``bent_normals``: the mean direction of those unoccluded rays (``n`` where all are blocked), in the
  low-poly's tangent space like the normal map.
- ``thickness``: the mean distance, capped at ``thickness_distance``, of cosine-weighted rays cast *into* the
  surface (about ``-n``), over that distance: 0 thin, 1 at least that thick.
- ``curvature``: the high-poly's mean curvature ``H = (k1 + k2) / 2`` at ``x`` (1/r on a sphere of radius r,
  1/(2r) on a cylinder; positive convex), from a per-vertex fit of the shape operator to the normals' change
  along the edges (vertices at the same position welded first, so hard edges read as sharp curvature).
- ``height``: the signed distance from the low-poly surface to ``x`` along the low-poly's normal (positive:
  the high-poly stands above the low-poly).
- ``object_normals``: ``n`` itself (object space, which engines use for static meshes).
- ``id``: the high-poly part (or material) ``x`` lies on, as a colour made from its name (the same name is the
  same colour in every bake).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .. import _native

if TYPE_CHECKING:
    from .rays import HighPoly

from .kinds import (  # noqa: E402, F401 - the tables, declared without numba (the CLI's options read them)
    AO_RAYS,
    BAKE_MAPS,
    CHANNELS,
    ID_BY,
    KINDS,
    MATERIAL_MAPS,
    NEUTRAL,
    RAY_MAPS,
    VECTOR_MAPS,
    MapKind,
)

RAY_BATCH = 1 << 20  #: hemisphere rays per Embree call


# ---------------------------------------------------------------- hemisphere rays
def hemisphere_kernel(points, normals, geo, seeds, rays, sign, offset, origins, directions) -> None:
    """Cosine-weighted rays about ``sign * normal`` from each point, moved ``offset`` off the surface along the
    geometric normal ``geo`` (turned to the side of the rays). A Hammersley set of ``rays`` points, rotated per
    sample by its seed (Cranley-Patterson), mapped to the disk and lifted (Malley's method); the frame about the
    normal is Duff et al. 2017's. Compiled (native/kernels.cpp), as the kernels below; their twins, the numba
    kernels they replaced, are in tests/twins/bake_maps.py."""
    _native.hemisphere(_c(points, np.float64), _c(normals, np.float64), _c(geo, np.float64), _c(seeds, np.int64),
                       int(rays), float(sign), float(offset), origins, directions)


def occlusion_kernel(hit, directions, normals, rays, ao, bent) -> None:
    """Per sample: the unoccluded share of its rays and their mean direction (the normal where none leave)."""
    _native.occlusion(_c(hit, np.int32), _c(directions, np.float32), _c(normals, np.float64), int(rays), ao, bent)


def distance_kernel(hit, tfar, rays, cap, out) -> None:
    """Per sample: the mean of min(distance, cap) over its rays (a miss counts as cap), over cap."""
    _native.distance(_c(hit, np.int32), _c(tfar, np.float64), int(rays), float(cap), out)


def _c(a, dtype) -> np.ndarray:
    return np.ascontiguousarray(a, dtype)


def hemisphere(hp: HighPoly, points: NDArray, normals: NDArray, geo: NDArray, seeds: NDArray, *, rays: int,
               distance: float, inward: bool = False, scene=None) -> tuple[NDArray, NDArray]:
    """Cast ``rays`` cosine-weighted rays per point, ``RAY_BATCH`` at a time.

    Outward (about ``normals``): (ao (n,), bent (n, 3)) against ``scene`` (default the high-poly's BVH);
    ``inward`` (about ``-normals``): (thickness (n,), unused)."""
    n = len(points)
    scene = hp.scene if scene is None else scene
    per = max(1, RAY_BATCH // rays)
    first = np.empty(n)
    second = np.empty((n, 3)) if not inward else np.empty((0, 3))
    offset = 1e-4 * hp.scale
    for a in range(0, n, per):
        b = min(n, a + per)
        m = (b - a) * rays
        origins = np.empty((m, 3), np.float32)
        directions = np.empty((m, 3), np.float32)
        hemisphere_kernel(points[a:b], normals[a:b], geo[a:b], seeds[a:b], rays, -1.0 if inward else 1.0, offset,
                          origins, directions)
        dists = np.full(m, distance, np.float32)
        if inward:
            r = scene.run(origins, directions, dists=dists, output=1)
            distance_kernel(r["primID"], r["tfar"].astype(np.float64), rays, float(distance), first[a:b])
        else:
            hit = scene.run(origins, directions, dists=dists, query="OCCLUDED")
            occlusion_kernel(hit, directions, normals[a:b], rays, first[a:b], second[a:b])
    return first, second


# ---------------------------------------------------------------- curvature
def _curvature_sums(pos, nrm, faces, sums) -> None:
    """Per vertex, the normal equations of a least-squares fit of the normal curvature along each edge,
    k(e) = (n_j - n_i).e / |e|^2, to the shape operator's quadratic form a u^2 + 2 b u v + c v^2 (u, v: the
    edge's direction in the tangent plane, in Duff et al.'s frame about n_i). Rusinkiewicz 2004's idea on the
    1-ring, exact on a sphere. Edges are visited per triangle corner (an inner edge twice, once from each of its
    triangles: the same weight for all). ``sums`` rows: the 6 entries of the symmetric 3x3, the 3 of the right
    side, the sum of k and the count."""
    _native.curvature_sums(_c(pos, np.float64), _c(nrm, np.float64), _c(faces, np.int64), sums)


def _curvature_solve(first, second, out) -> None:
    """H = (a + c) / 2 per vertex from the two halves' sums (Cramer's rule; the mean normal curvature where
    too few directions were seen to fit)."""
    _native.curvature_solve(_c(first, np.float64), _c(second, np.float64), out)


def vertex_curvature(positions: NDArray, faces: NDArray, normals: NDArray) -> NDArray:
    """Mean curvature per vertex (1/scene units, positive convex), vertices at one position welded first.
    The sums run in two threads over the two halves of the triangles (always two, so the bits do not depend
    on the machine)."""
    from concurrent.futures import ThreadPoolExecutor

    pos32 = np.ascontiguousarray(positions, np.float32)
    # weld: one id per distinct position (a 1-D unique of the 12 bytes is much faster than unique(axis=0))
    _, first, inverse = np.unique(pos32.view(np.dtype((np.void, 12))).reshape(-1), return_index=True,
                                  return_inverse=True)
    inverse = inverse.reshape(-1)
    nv = len(first)
    nrm = np.asarray(normals, np.float64)
    welded_n = np.stack([np.bincount(inverse, nrm[:, k], minlength=nv) for k in range(3)], -1)
    ln = np.linalg.norm(welded_n, axis=1, keepdims=True)
    welded_n = np.divide(welded_n, ln, out=np.zeros_like(welded_n), where=ln > 0)
    welded_p = pos32[first].astype(np.float64)
    tri = inverse[np.asarray(faces, np.int64)]
    half = len(tri) // 2
    sums = [np.zeros((nv, 11)), np.zeros((nv, 11))]
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda k: _curvature_sums(welded_p, welded_n, tri[half * k: len(tri) if k else half],
                                                sums[k]), (0, 1)))
    h = np.empty(nv)
    _curvature_solve(sums[0], sums[1], h)
    return h[inverse]


# ---------------------------------------------------------------- ids
def id_colour(name: str) -> tuple[int, int, int]:
    """A stable, distinct-looking sRGB colour for a name: hue from its CRC-32, saturation and value fixed."""
    import colorsys

    h = zlib.crc32(name.encode("utf-8"))
    hue = (h & 0xFFFF) / 65536.0
    sat = 0.55 + 0.4 * ((h >> 16) & 0xFF) / 255.0
    val = 0.7 + 0.3 * ((h >> 24) & 0xFF) / 255.0
    r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
    return round(r * 255), round(g * 255), round(b * 255)


# ---------------------------------------------------------------- names
SUFFIXES = ("_low", "_high", "_lp", "_hp", "_lo", "_hi")


def match_key(name: str) -> str:
    """The bake group a part belongs to: its name without a trailing ``_low``/``_high`` (also ``_lp``/``_hp``,
    ``_lo``/``_hi``; any case, ``.``, ``-`` or a space instead of ``_``) and without Blender's ``.001``."""
    import re

    s = re.sub(r"\.\d{3}$", "", name.strip())
    low = s.lower()
    for suffix in SUFFIXES:
        for sep in ("_", ".", "-", " "):
            tail = sep + suffix[1:]
            if low.endswith(tail):
                return low[: -len(tail)]
    return low



@dataclass(frozen=True)
class Look:
    """What a high-poly part's material says about its surface, for the albedo, roughness and metallic maps:
    glTF's factors, and the textures as linear floats (base colour decoded from sRGB) with the UV set and
    KHR_texture_transform matrix each reads."""

    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_texture: NDArray | None = None  #: (H, W, C) float32, linear
    base_uv: tuple[int, NDArray] = (0, np.eye(3))
    metallic: float = 1.0
    roughness: float = 1.0
    mr_texture: NDArray | None = None  #: (H, W, C) float32: roughness in G, metalness in B
    mr_uv: tuple[int, NDArray] = (0, np.eye(3))


def look_values(look: Look, uvs: list[NDArray], colors: NDArray | None, want: tuple[str, ...]) -> dict[str, NDArray]:
    """The material maps at points of one look: ``uvs`` are the points' interpolated UV sets, ``colors`` their
    vertex colours (linear RGBA) or None. Textures are sampled as a GPU's LINEAR + REPEAT sampler would."""
    from .verify import bilinear

    n = len(uvs[0]) if uvs else len(colors) if colors is not None else 0
    out: dict[str, NDArray] = {}

    def sample(texture: NDArray, where: tuple[int, NDArray]) -> NDArray:
        k, m = where
        uv = uvs[k] if k < len(uvs) else uvs[0]
        t = np.concatenate([uv, np.ones((len(uv), 1))], 1) @ np.asarray(m, np.float64).T
        return bilinear(texture, t[:, 0], t[:, 1])[0]

    if "albedo" in want:
        rgb = np.tile(np.asarray(look.base_color[:3], np.float64), (n, 1))
        if look.base_texture is not None and uvs:
            tex = sample(look.base_texture, look.base_uv)
            rgb *= tex[:, :3] if tex.shape[1] >= 3 else tex[:, :1]
        if colors is not None:
            rgb *= colors[:, :3]
        out["albedo"] = rgb
    if "roughness" in want or "metallic" in want:
        mr = sample(look.mr_texture, look.mr_uv) if look.mr_texture is not None and uvs else None
        if "roughness" in want:
            r = np.full(n, look.roughness)
            out["roughness"] = (r * mr[:, 1] if mr is not None and mr.shape[1] > 1 else r)[:, None]
        if "metallic" in want:
            m = np.full(n, look.metallic)
            out["metallic"] = (m * mr[:, 2] if mr is not None and mr.shape[1] > 2 else m)[:, None]
    return out
