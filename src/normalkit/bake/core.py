"""``bake_normals``: high-poly detail into a low-poly's normal map (frame rule and bake check: docs/conventions.md)."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import IO

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from ..frame import FRAMES
from ..mesh import Mesh
from .raster import rasterize_uv
from .rays import HighPoly

SPACES = ("tangent", "object")
MAX_SIZE = 16384
CHUNK = 1 << 18  # rays per Embree call; also the progress step


@dataclass
class BakeReport:
    size: tuple[int, int]
    texels_covered: int  #: texels holding baked values (inside an island or within a texel of one)
    texels_inside: int  #: of those, texels whose centre lies inside a triangle
    misses: int  #: texels no ray reached (their value came from the nearest high-poly point)
    fallbacks: dict[str, int]  #: {"outward": rays that hit only looking outward, "nearest": nearest-point fills}
    overlap_share: float  #: share of inside texels covered by two or more triangles (overlapping UVs)
    extrusion: float
    max_distance: float
    samples: int
    seconds: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class BakeResult:
    normals: NDArray  #: (H, W, 3) float32 unit vectors, Y+ (tangent space) or object space
    covered: NDArray  #: (H, W) bool
    inside: NDArray  #: (H, W) bool
    miss: NDArray  #: (H, W) bool: filled from the nearest point, no ray hit
    report: BakeReport
    low: Mesh  #: the low-poly as baked: with the normals and tangents the map belongs to
    high: HighPoly  #: the high-poly's BVH, for verify_bake without building it again


def merge_high(highs: Mesh | list[Mesh]) -> HighPoly:
    """One BVH for one or several high-poly meshes (face normals where a mesh has no normals)."""
    meshes = [highs] if isinstance(highs, Mesh) else list(highs)
    if not meshes or sum(len(m.faces) for m in meshes) == 0:
        raise NormalkitError("high: no high-poly triangles given")
    offs = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    pos = np.concatenate([m.positions for m in meshes])
    faces = np.concatenate([m.faces + o for m, o in zip(meshes, offs, strict=True)])
    if all(m.normals is not None for m in meshes):
        return HighPoly(pos, faces, np.concatenate([m.normals for m in meshes if m.normals is not None]))
    if any(m.normals is not None for m in meshes):
        from ..mesh import vertex_normals

        normals = np.concatenate([m.normals if m.normals is not None else vertex_normals(m.positions, m.faces)
                                  for m in meshes])
        return HighPoly(pos, faces, normals)
    return HighPoly(pos, faces, None)


@dataclass
class SurfaceSamples:
    """Low-poly attributes interpolated exactly as the renderer's vertex stage hands them on."""

    p: NDArray
    vn: NDArray  #: unnormalised
    vt: NDArray  #: unnormalised
    w: NDArray
    origin: NDArray
    direction: NDArray
    length: NDArray


def sample_surface(low: Mesh, tri: NDArray, bary: NDArray, *, extrusion: float, max_distance: float,
                   cage: Mesh | None = None) -> SurfaceSamples:
    from ._kernels import surface_kernel

    n = len(tri)
    s = SurfaceSamples(p=np.empty((n, 3)), vn=np.empty((n, 3)), vt=np.empty((n, 3)), w=np.empty(n),
                       origin=np.empty((n, 3), np.float32), direction=np.empty((n, 3), np.float32),
                       length=np.empty(n, np.float32))
    tan = low.tangents if low.tangents is not None else np.zeros((len(low.positions), 4), np.float32)
    cage_pos = cage.positions if cage is not None else np.zeros((0, 3), np.float32)
    surface_kernel(low.positions, low.normals, tan, low.faces, cage_pos, np.asarray(tri, np.int64),
                   np.ascontiguousarray(bary, np.float64), float(extrusion), float(max_distance),
                   s.p, s.vn, s.vt, s.w, s.origin, s.direction, s.length)
    return s


def trace(high: HighPoly, s: SurfaceSamples, max_distance: float, counts: dict[str, int],
          progress=None) -> tuple[NDArray, NDArray]:
    """High-poly normals seen from the samples: inward ray, then outward, then the nearest point.

    Returns (normals (n, 3), miss (n,) bool: no ray hit, value from the nearest point)."""
    n = len(s.p)
    normals = np.empty((n, 3))
    tri, bary, _ = high.cast(s.origin, s.direction, s.length)
    hit = tri >= 0
    if hit.any():
        normals[hit] = high.normal_at(tri[hit], bary[hit])
    missed = np.nonzero(~hit)[0]
    if len(missed):  # look outward, beyond the extrusion
        tri, bary, _ = high.cast(s.origin[missed], -s.direction[missed], np.full(len(missed), max_distance))
        ok = tri >= 0
        normals[missed[ok]] = high.normal_at(tri[ok], bary[ok])
        counts["outward"] += int(ok.sum())
        missed = missed[~ok]
    if len(missed):
        tri, bary = high.nearest(s.p[missed])
        normals[missed] = high.normal_at(tri, bary)
        counts["nearest"] += len(missed)
    miss = np.zeros(n, bool)
    miss[missed] = True
    if progress is not None:
        progress.update(n)
    return normals, miss


def transfer(s: SurfaceSamples, n_high: NDArray, *, space: str, frame: str) -> NDArray:
    """Tangent-space samples m (the exact inverse of the renderer's frame rule), or object-space normals."""
    if space == "object":
        return n_high
    from ._kernels import to_tangent_kernel

    m = np.empty_like(n_high)
    to_tangent_kernel(s.vn, s.vt, s.w, n_high, frame == "orthonormal", m)
    return m


def _jitter(samples: int, seed: int = 0) -> list[tuple[float, float]]:
    if samples == 1:
        return [(0.0, 0.0)]
    k = int(np.ceil(np.sqrt(samples)))
    rng = np.random.default_rng(seed)
    cells = [((i + rng.random()) / k - 0.5, (j + rng.random()) / k - 0.5) for i in range(k) for j in range(k)]
    return cells[:samples]


def check_inputs(low: Mesh, size: int | tuple[int, int], samples: int, padding: int, space: str, frame: str,
                 extrusion: float | None, max_distance: float | None, cage: Mesh | None) -> tuple[int, int]:
    if isinstance(size, int | np.integer):
        size = (int(size), int(size))
    if not isinstance(size, tuple | list) or len(size) != 2:
        raise NormalkitError(f"size: expected a positive whole number of texels up to {MAX_SIZE}, got {size!r}")
    w, h = size
    if not all(isinstance(v, int | np.integer) and 0 < v <= MAX_SIZE for v in (w, h)):
        raise NormalkitError(f"size: expected a positive whole number of texels up to {MAX_SIZE}, got {size!r}")
    if low.uv is None:
        raise NormalkitError(f"low: mesh {low.name!r} has no texture coordinates; a bake writes into its UVs")
    if samples < 1 or samples > 64:
        raise NormalkitError(f"samples: expected 1 to 64, got {samples}")
    if padding < 0:
        raise NormalkitError(f"padding: expected >= 0 texels, got {padding}")
    if space not in SPACES:
        raise NormalkitError(f"space: expected one of {', '.join(SPACES)}, got {space!r}")
    if frame not in FRAMES:
        raise NormalkitError(f"frame: expected one of {', '.join(FRAMES)}, got {frame!r}")
    for name, v in (("extrusion", extrusion), ("max_distance", max_distance)):
        if v is not None and (not np.isfinite(v) or v < 0):
            raise NormalkitError(f"{name}: expected a distance >= 0, got {v}")
    if cage is not None and (cage.positions.shape != low.positions.shape or not np.array_equal(cage.faces, low.faces)):
        raise NormalkitError(f"cage: its topology differs from the low-poly's ({len(cage.positions)} vertices / "
                             f"{len(cage.faces)} triangles against {len(low.positions)} / {len(low.faces)})")
    return int(w), int(h)


def default_distances(low: Mesh, extrusion: float | None, max_distance: float | None) -> tuple[float, float]:
    """Defaults: extrusion 2 % and max distance 4 % of the low-poly's bounding-box diagonal."""
    lo, hi = low.bounds()
    diag = float(np.linalg.norm(hi - lo)) or 1.0
    return (0.02 * diag if extrusion is None else float(extrusion),
            0.04 * diag if max_distance is None else float(max_distance))


def bake_normals(
    high: Mesh | list[Mesh],
    low: Mesh,
    *,
    size: int | tuple[int, int] = 1024,
    extrusion: float | None = None,
    max_distance: float | None = None,
    cage: Mesh | None = None,
    samples: int = 1,
    padding: int = 16,
    space: str = "tangent",
    frame: str = "mikktspace",
    y: str = "opengl",
    progress: IO[str] | None = None,
) -> BakeResult:
    """Bake the high-poly's normals into the low-poly's UV layout (UV set 0).

    Per covered texel the low-poly surface point, normal and tangent are interpolated as the renderer's
    vertex stage produces them; a ray from that point pushed out by ``extrusion`` along the normal (or from
    the ``cage``, a mesh of the same topology) is cast inward, and the nearest hit within ``max_distance``
    beyond the surface gives the high-poly normal (interpolated vertex normals, or face normals). Misses look
    outward, then take the nearest high-poly point, and are reported. ``space='tangent'`` stores the exact
    inverse of the renderer's frame rule ``frame``; ``'object'`` stores the object-space normal. ``samples``
    jittered samples per texel are averaged; uncovered texels take the nearest covered value up to
    ``padding`` texels away. ``y`` is the green convention of the returned map ('opengl', Y+, is normalkit's
    own; 'directx' negates Y). ``progress`` (a stream) shows a progress bar of the rays.
    """
    from ..conventions import parse_green

    y_sign = parse_green(y).y_sign
    w, h = check_inputs(low, size, samples, padding, space, frame, extrusion, max_distance, cage)
    extrusion, max_distance = default_distances(low, extrusion, max_distance)
    seconds: dict[str, float] = {}
    notes: list[str] = []
    t0 = time.perf_counter()
    if low.normals is None:
        from ..mesh import vertex_normals

        low = low.with_(normals=vertex_normals(low.positions, low.faces))
        notes.append("low-poly normals were missing: computed angle-weighted vertex normals")
    if space == "tangent" and low.tangents is None:
        if cage is not None:  # MikkTSpace re-welds the vertices, and the cage would no longer match them
            raise NormalkitError("cage: give the low-poly with its tangents, so its vertices match the cage's")
        from ..tangents import compute_tangents

        low, _ = compute_tangents(low)
        notes.append("low-poly tangents were missing: computed MikkTSpace tangents (save the low-poly with them)")
    hp = high if isinstance(high, HighPoly) else merge_high(high)
    seconds["bvh"] = time.perf_counter() - t0

    acc = np.zeros((h, w, 3))
    covered = np.zeros((h, w), bool)
    inside_any = np.zeros((h, w), bool)
    miss = np.zeros((h, w), bool)
    counts = {"outward": 0, "nearest": 0}
    overlap_texels = 0
    bar = None
    if progress is not None:
        from tqdm import tqdm

        bar = tqdm(total=0, unit="ray", unit_scale=True, file=progress, desc="bake", disable=None)
    for k, offset in enumerate(_jitter(samples)):
        t = time.perf_counter()
        tri, bary, inside, overlap = rasterize_uv(low.uvs[0], low.faces, w, h, dilate=1.0, offset=offset)
        seconds["rasterize"] = seconds.get("rasterize", 0.0) + time.perf_counter() - t
        if k == 0:
            overlap_texels = int(overlap.sum())
        sel = np.nonzero(tri.reshape(-1) >= 0)[0]
        if bar is not None:
            bar.total += len(sel)
            bar.refresh()
        t = time.perf_counter()
        flat_tri, flat_bary = tri.reshape(-1), bary.reshape(-1, 3)

        def job(a: int, b: int, sel=sel, flat_tri=flat_tri, flat_bary=flat_bary) -> tuple[int, int, NDArray, NDArray]:
            idx = sel[a:b]
            s = sample_surface(low, flat_tri[idx], flat_bary[idx], extrusion=extrusion, max_distance=max_distance,
                               cage=cage)
            local = {"outward": 0, "nearest": 0}
            n_high, missed = trace(hp, s, max_distance, local, bar)
            for key in counts:
                counts[key] += local[key]
            return a, b, transfer(s, n_high, space=space, frame=frame), missed

        # texel-order chunks, two at a time: the kernels release the GIL and Embree's rays stay coherent
        with ThreadPoolExecutor(2) as pool:
            chunks = [(a, min(len(sel), a + CHUNK)) for a in range(0, len(sel), CHUNK)]
            for a, b, m, missed in pool.map(lambda ab: job(*ab), chunks):
                idx = sel[a:b]
                acc.reshape(-1, 3)[idx] += m
                miss.reshape(-1)[idx[missed]] = True
        covered.reshape(-1)[sel] = True
        inside_any |= inside
        seconds["rays"] = seconds.get("rays", 0.0) + time.perf_counter() - t
    if bar is not None:
        bar.close()
    t = time.perf_counter()
    length = np.linalg.norm(acc, axis=-1, keepdims=True)
    normals = np.zeros((h, w, 3), np.float32)
    normals[..., 2] = 1.0
    np.divide(acc, length, out=normals, where=covered[..., None] & (length > 0), casting="unsafe")
    if padding > 0 and covered.any() and not covered.all():
        from scipy.ndimage import distance_transform_edt

        dist, (ii, jj) = distance_transform_edt(~covered, return_indices=True)
        fill = ~covered & (dist <= padding)
        normals[fill] = normals[ii[fill], jj[fill]]
    seconds["padding"] = time.perf_counter() - t
    n_inside = int(inside_any.sum())
    share = overlap_texels / max(n_inside, 1)
    if overlap_texels:
        notes.append(f"overlapping UVs: {share:.1%} of the inside texels are covered by two or more triangles "
                     "(the last one drawn wins)")
    if counts["nearest"]:
        notes.append(f"{counts['nearest']} texel(s) saw no high-poly surface along their rays (raise max_distance or "
                     "extrusion): filled from the nearest high-poly point, marked in the miss mask")
    if y_sign < 0 and space == "tangent":
        normals[..., 1] *= -1.0
    report = BakeReport((w, h), int(covered.sum()), n_inside, int(miss.sum()), counts, share, extrusion, max_distance,
                        samples, {k: round(v, 3) for k, v in seconds.items()}, notes)
    return BakeResult(normals, covered, inside_any, miss, report, low, hp)
