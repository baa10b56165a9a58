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

import numba
import numpy as np
from numpy.typing import NDArray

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
