"""``bake_normals``: high-poly detail into a low-poly's normal map (frame rule and bake check: docs/conventions.md)."""

from __future__ import annotations

import threading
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
    maps: dict = field(default_factory=dict)  #: per other map: its range and settings
    #: whether the rays could reach the high-poly (normalkit.bake.reach.Reach as a dict)
    reach: dict = field(default_factory=dict)
    #: what makes the map wrong, with the option to change (rays that could not reach the detail)
    warnings: list[str] = field(default_factory=list)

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
    maps: dict[str, NDArray] = field(default_factory=dict)  #: the other maps asked for, (H, W, C) float32


def merge_high(highs: Mesh | list[Mesh], materials: list[str] | None = None, looks: list | None = None) -> HighPoly:
    """One BVH for one or several high-poly meshes (face normals where a mesh has no normals); each mesh is a
    part, named by its ``name`` (for ``id`` maps and name matching); ``materials`` names each mesh's material
    (default: "material <its index>") and ``looks`` gives each its :class:`~normalkit.bake.maps.Look` (the
    albedo, roughness and metallic maps read them; None: white, rough, metallic factors of 1)."""
    meshes = [highs] if isinstance(highs, Mesh) else list(highs)
    if materials is None:
        materials = ["" if m.material is None else f"material {m.material}" for m in meshes]
    if not meshes or sum(len(m.faces) for m in meshes) == 0:
        raise NormalkitError("high: no high-poly triangles given")
    offs = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    pos = np.concatenate([m.positions for m in meshes])
    faces = np.concatenate([m.faces + o for m, o in zip(meshes, offs, strict=True)])
    names = tuple(dict.fromkeys(m.name for m in meshes))
    mat_names = tuple(dict.fromkeys(materials))
    part = np.concatenate([np.full(len(m.faces), names.index(m.name), np.int32) for m in meshes])
    material = np.concatenate([np.full(len(m.faces), mat_names.index(k), np.int32)
                               for m, k in zip(meshes, materials, strict=True)])
    normals = None
    if all(m.normals is not None for m in meshes):
        normals = np.concatenate([m.normals for m in meshes if m.normals is not None])
    elif any(m.normals is not None for m in meshes):
        from ..mesh import vertex_normals

        normals = np.concatenate([m.normals if m.normals is not None else vertex_normals(m.positions, m.faces)
                                  for m in meshes])
    sets = max((len(m.uvs) for m in meshes), default=0)
    uvs = [np.concatenate([m.uvs[k] if k < len(m.uvs) else m.uvs[0] if m.uvs else
                           np.zeros((len(m.positions), 2), np.float32) for m in meshes]) for k in range(sets)]
    colors = None
    if any(m.colors is not None for m in meshes):
        colors = np.concatenate([m.colors if m.colors is not None else np.ones((len(m.positions), 4), np.float32)
                                 for m in meshes])
    by_name: dict[str, object] = {}
    for k, look in zip(materials, looks or [None] * len(meshes), strict=True):
        by_name.setdefault(k, look)
    return HighPoly(pos, faces, normals, part=part, names=names, materials=mat_names, material=material, uvs=uvs,
                    colors=colors, looks=tuple(by_name[k] for k in mat_names))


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
          progress=None) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The high-poly point each sample sees: inward ray, then outward, then the nearest point.

    Returns (normals (n, 3), miss (n,) bool: no ray hit, value from the nearest point, triangle (n,),
    barycentrics (n, 3)) on the high-poly. ``counts`` gains the fall-backs ("outward", "nearest") and, where it
    has the key, the rays whose first hit was a back face ("inside")."""
    n = len(s.p)
    tri, bary, _ = high.cast(s.origin, s.direction, s.length)
    tri = tri.astype(np.int64)
    if "inside" in counts:  # a first hit on a back face: the ray started inside the high-poly
        hit = np.nonzero(tri >= 0)[0]
        facing = np.einsum("ij,ij->i", high.face_normals[tri[hit]].astype(np.float64), s.direction[hit])
        counts["inside"] += int((facing > 0).sum())
    missed = np.nonzero(tri < 0)[0]
    if len(missed):  # look outward, beyond the extrusion
        t2, b2, _ = high.cast(s.origin[missed], -s.direction[missed], np.full(len(missed), max_distance))
        ok = t2 >= 0
        tri[missed[ok]], bary[missed[ok]] = t2[ok], b2[ok]
        counts["outward"] += int(ok.sum())
        missed = missed[~ok]
    if len(missed):
        tri[missed], bary[missed] = high.nearest(s.p[missed])
        counts["nearest"] += len(missed)
    miss = np.zeros(n, bool)
    miss[missed] = True
    if progress is not None:
        progress.update(n)
    return high.normal_at(tri, bary), miss, tri, bary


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


@dataclass(frozen=True)
class MapSettings:
    """What the maps beside the normal map need (normalkit.bake.maps): which ones, and their ray settings."""

    maps: tuple[str, ...] = ()  #: names from normalkit.bake.maps.BAKE_MAPS
    rays: int = 64  #: hemisphere rays per sample (ao, bent_normals, thickness)
    ao_distance: float | None = None  #: default 10 % of the low-poly's bounding-box diagonal
    ao_low: bool = False  #: the low-poly occludes too
    thickness_distance: float | None = None  #: default 10 % of the diagonal
    id_by: str = "mesh"  #: "mesh" (part names) or "material"

    def check(self) -> None:
        from .maps import AO_RAYS, BAKE_MAPS, ID_BY

        for name in self.maps:
            if name not in BAKE_MAPS:
                raise NormalkitError(f"{name}: not a map bake writes; expected one of {', '.join(BAKE_MAPS)}",
                                     option=name)
        if not AO_RAYS[0] <= self.rays <= AO_RAYS[1]:
            raise NormalkitError(f"ao_rays: expected {AO_RAYS[0]} to {AO_RAYS[1]}, got {self.rays}", option="ao_rays")
        for name in ("ao_distance", "thickness_distance"):
            v = getattr(self, name)
            if v is not None and (not np.isfinite(v) or v <= 0):
                raise NormalkitError(f"{name}: expected a distance > 0, got {v}", option=name)
        if self.id_by not in ID_BY:
            raise NormalkitError(f"id_by: expected one of {', '.join(ID_BY)}, got {self.id_by!r}", option="id_by")


def _groups(hp: HighPoly, low_part: NDArray, low_names: tuple[str, ...], match_names: bool,
            notes: list[str]) -> tuple[list[HighPoly], NDArray]:
    """The BVHs rays are cast against and, per low-poly triangle, which one: all high-poly parts, or with
    ``match_names`` the parts of the same bake group (normalkit.bake.maps.match_key); a low-poly part without
    high-poly parts of its group sees all of them."""
    if not match_names:
        return [hp], np.zeros(len(low_part), np.int64)
    from .maps import match_key

    keys = [match_key(n) for n in hp.names]
    groups: list[HighPoly] = []
    index: dict[str, int] = {}
    for key in dict.fromkeys(keys):
        parts = [i for i, k in enumerate(keys) if k == key]
        index[key] = len(groups)
        groups.append(hp.subset(np.nonzero(np.isin(hp.part, parts))[0]))
    which = np.empty(len(low_names), np.int64)
    lonely = []
    for i, name in enumerate(low_names):
        g = index.get(match_key(name))
        if g is None:
            lonely.append(name)
            g = len(groups)
        which[i] = g
    low_keys = {match_key(n) for n in low_names}
    unused = [n for n, k in zip(hp.names, keys, strict=True) if k not in low_keys]
    if unused and not lonely:  # (a lonely low-poly part sees every high-poly part, these included)
        notes.append(f"match_names: no low-poly part matches the high-poly part(s) "
                     f"{', '.join(map(repr, unused[:5]))}{' ...' if len(unused) > 5 else ''}: not baked (name a "
                     "low-poly part after each, or bake without match_names)")
    if lonely:
        groups.append(hp)
        notes.append(f"match_names: no high-poly part matches {', '.join(map(repr, lonely[:5]))}"
                     f"{' ...' if len(lonely) > 5 else ''}: baked against all high-poly parts")
    return groups, which[low_part]


def _extra(hp: HighPoly, s: SurfaceSamples, tri: NDArray, bary: NDArray, n_high: NDArray, seeds: NDArray,
           settings: MapSettings, *, ao_distance: float, thickness_distance: float, space: str, frame: str,
           low: Mesh) -> dict[str, NDArray]:
    """The requested maps' values at the samples, from the high-poly points the bake's rays found."""
    from .maps import MATERIAL_MAPS, RAY_MAPS, hemisphere

    want = settings.maps
    out: dict[str, NDArray] = {}
    x = hp.point_at(tri, bary) if any(m in want for m in RAY_MAPS) else None
    if "object_normals" in want:
        out["object_normals"] = n_high
    geo = hp.face_normals[tri].astype(np.float64) if x is not None else None
    if ("ao" in want or "bent_normals" in want) and x is not None and geo is not None:
        scene = hp.occluders(low.positions, low.faces) if settings.ao_low else None
        ao, bent = hemisphere(hp, x, n_high, geo, seeds, rays=settings.rays, distance=ao_distance, scene=scene)
        if "ao" in want:
            out["ao"] = ao[:, None]
        if "bent_normals" in want:
            out["bent_normals"] = transfer(s, bent, space=space, frame=frame)
    if "thickness" in want and x is not None and geo is not None:
        out["thickness"] = hemisphere(hp, x, n_high, geo, seeds, rays=settings.rays, distance=thickness_distance,
                                      inward=True)[0][:, None]
    if "height" in want or "curvature" in want:
        from ._kernels import hit_values_kernel

        n = len(tri)
        height = np.empty(n if "height" in want else 0)
        curv = np.empty(n if "curvature" in want else 0)
        hit_values_kernel(hp.positions, hp.faces, hp.curvature if len(curv) else np.zeros(1), tri, bary, s.p,
                          s.direction, height, curv)
        if len(height):
            out["height"] = height[:, None]
        if len(curv):
            out["curvature"] = curv[:, None]
    if "id" in want:
        out["id"] = (hp.part if settings.id_by == "mesh" else hp.material)[tri].astype(np.float64)[:, None]
    material_maps = tuple(m for m in want if m in MATERIAL_MAPS)
    if material_maps:
        out.update(_material_values(hp, tri, bary, material_maps))
    return out


def _material_values(hp: HighPoly, tri: NDArray, bary: NDArray, want: tuple[str, ...]) -> dict[str, NDArray]:
    """Albedo, roughness, metallic at the hits: each material's Look at its triangles' interpolated UVs."""
    from .maps import CHANNELS, Look, look_values

    out = {name: np.empty((len(tri), CHANNELS[name])) for name in want}
    mat = hp.material[tri]
    corners = hp.faces[tri]

    def at(values: NDArray, sel: NDArray) -> NDArray:
        return np.einsum("nk,nkc->nc", bary[sel], values[corners[sel]].astype(np.float64))

    for mi in np.unique(mat):
        sel = np.nonzero(mat == mi)[0]
        look = hp.looks[mi] if mi < len(hp.looks) and hp.looks[mi] is not None else Look()
        got = look_values(look, [at(u, sel) for u in hp.uvs], None if hp.colors is None else at(hp.colors, sel),
                          want)
        for name, v in got.items():
            out[name][sel] = v
    return out


def bake_normals(
    high: Mesh | list[Mesh] | HighPoly,
    low: Mesh | list[Mesh],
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
    maps: MapSettings | None = None,
    match_names: bool = False,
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

    ``maps`` adds the maps of :data:`normalkit.bake.maps.BAKE_MAPS` from the same hits (``result.maps``).
    ``high`` and ``low`` may be lists of meshes, the parts of one model: with ``match_names`` a low-poly part
    takes rays only from the high-poly parts of its name (``body_low`` from ``body_high``).

    ``result.report.warnings`` says when the rays could not reach the high-poly (detail above the rays' start
    or below their end, rays that started inside it: :mod:`normalkit.bake.reach`), with the distance to set.
    """
    from ..conventions import parse_green
    from ..mesh import merge

    settings = maps or MapSettings()
    settings.check()
    y_sign = parse_green(y).y_sign
    low_parts = [low] if isinstance(low, Mesh) else list(low)
    if not low_parts:
        raise NormalkitError("low: no low-poly mesh given")
    low_names = tuple(m.name for m in low_parts)
    low_part = np.concatenate([np.full(len(m.faces), i, np.int64) for i, m in enumerate(low_parts)])
    low = low_parts[0] if len(low_parts) == 1 else merge(low_parts, name=low_parts[0].name)
    w, h = check_inputs(low, size, samples, padding, space, frame, extrusion, max_distance, cage)
    extrusion, max_distance = default_distances(low, extrusion, max_distance)
    diag = float(np.linalg.norm(np.subtract(*low.bounds()[::-1]))) or 1.0
    ao_distance = settings.ao_distance or 0.1 * diag
    thickness_distance = settings.thickness_distance or 0.1 * diag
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
    groups, low_group = _groups(hp, low_part, low_names, match_names, notes)
    seconds["bvh"] = time.perf_counter() - t0
    if "curvature" in settings.maps:  # once per BVH, before the threads that read it
        t = time.perf_counter()
        for g in groups:
            g.curvature  # noqa: B018 - computed and kept on first use
        seconds["curvature"] = time.perf_counter() - t

    from .maps import CHANNELS

    wanted = ("normal", *settings.maps)
    acc = {name: np.zeros((h, w, CHANNELS[name])) for name in wanted if name != "id"}
    ids = np.full((h, w), -1, np.int64) if "id" in wanted else None
    count = np.zeros((h, w), np.int32)
    covered = np.zeros((h, w), bool)
    inside_any = np.zeros((h, w), bool)
    miss = np.zeros((h, w), bool)
    counts = {"outward": 0, "nearest": 0, "inside": 0}
    rays = 0
    lock = threading.Lock()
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
        rays += len(sel)
        if bar is not None:
            bar.total += len(sel)
            bar.refresh()
        t = time.perf_counter()
        flat_tri, flat_bary = tri.reshape(-1), bary.reshape(-1, 3)

        def job(a: int, b: int, sel=sel, flat_tri=flat_tri, flat_bary=flat_bary, k=k) -> None:
            """One chunk of texels, start to finish (the chunks of a pass are disjoint texels, so each thread
            adds into the accumulators without locks; the kernels release the GIL)."""
            from ._kernels import scatter_add_kernel

            idx = sel[a:b]
            group = low_group[flat_tri[idx]]
            values: dict[str, NDArray] = {}
            missed = np.zeros(len(idx), bool)
            local = {"outward": 0, "nearest": 0, "inside": 0}
            for g in np.unique(group):
                part = np.nonzero(group == g)[0] if len(groups) > 1 else slice(None)
                gi = idx[part]
                s = sample_surface(low, flat_tri[gi], flat_bary[gi], extrusion=extrusion, max_distance=max_distance,
                                   cage=cage)
                n_high, m, htri, hbary = trace(groups[g], s, max_distance, local, bar)
                got = {"normal": transfer(s, n_high, space=space, frame=frame)}
                if settings.maps:
                    got.update(_extra(groups[g], s, htri, hbary, n_high, gi * 64 + k, settings,
                                      ao_distance=ao_distance, thickness_distance=thickness_distance, space=space,
                                      frame=frame, low=low))
                if len(groups) == 1:
                    values, missed = got, m
                    break
                for name, v in got.items():
                    if name not in values:
                        values[name] = np.empty((len(idx), v.shape[1]))
                    values[name][part] = v
                missed[part] = m
            for name, v in values.items():
                if name == "id" and ids is not None:
                    flat = ids.reshape(-1)
                    fresh = flat[idx] < 0
                    flat[idx[fresh]] = v[fresh, 0].astype(np.int64)
                else:
                    scatter_add_kernel(acc[name].reshape(-1, v.shape[1]), idx, np.ascontiguousarray(v, np.float64))
            count.reshape(-1)[idx] += 1
            miss.reshape(-1)[idx[missed]] = True
            with lock:
                for key in counts:
                    counts[key] += local[key]

        # texel-order chunks, two at a time: the kernels release the GIL and Embree's rays stay coherent
        with ThreadPoolExecutor(2) as pool:
            chunks = [(a, min(len(sel), a + CHUNK)) for a in range(0, len(sel), CHUNK)]
            list(pool.map(lambda ab: job(*ab), chunks))
        covered.reshape(-1)[sel] = True
        inside_any |= inside
        seconds["rays"] = seconds.get("rays", 0.0) + time.perf_counter() - t
    if bar is not None:
        bar.close()
    t = time.perf_counter()
    out = _finish(acc, ids, count, covered, padding)
    seconds["padding"] = time.perf_counter() - t
    normals = out.pop("normal")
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
        if "bent_normals" in out:
            out["bent_normals"][..., 1] *= -1.0
    t = time.perf_counter()
    from .reach import reach

    r = reach(hp, low, extrusion=extrusion, max_distance=max_distance, cage=cage)
    r.inside_rays, r.rays = counts.pop("inside"), rays
    seconds["reach"] = time.perf_counter() - t
    report = BakeReport((w, h), int(covered.sum()), n_inside, int(miss.sum()), counts, share, extrusion, max_distance,
                        samples, {k: round(v, 3) for k, v in seconds.items()}, notes, reach=r.to_dict(),
                        warnings=r.warnings(extrusion=extrusion, max_distance=max_distance, cage=cage is not None))
    if settings.maps:
        report.maps = _map_report(out, covered, settings, ao_distance, thickness_distance, hp)
    return BakeResult(normals, covered, inside_any, miss, report, low, hp, out)


def _finish(acc: dict[str, NDArray], ids: NDArray | None, count: NDArray, covered: NDArray,
            padding: int) -> dict[str, NDArray]:
    """Per map: the mean of its samples (unit vectors renormalised), float32, padded from the nearest covered
    texel up to ``padding`` texels; texels beyond hold the map's neutral value."""
    from ._kernels import mean_kernel, normalize_kernel
    from .maps import NEUTRAL, VECTOR_MAPS

    out: dict[str, NDArray] = {}

    for name, a in acc.items():
        v = np.empty(a.shape, np.float32)
        v[...] = np.asarray(NEUTRAL[name], np.float32)
        c = a.shape[-1]
        if name in VECTOR_MAPS:  # unit vectors: the mean's direction
            normalize_kernel(a.reshape(-1, 3), covered.reshape(-1), v.reshape(-1, 3))
        else:
            mean_kernel(a.reshape(-1, c), count.reshape(-1), covered.reshape(-1), v.reshape(-1, c))
        out[name] = v
    if ids is not None:
        out["id"] = ids.astype(np.float32)[..., None]
    if padding > 0 and covered.any() and not covered.all():
        from scipy.ndimage import distance_transform_edt

        dist, (ii, jj) = distance_transform_edt(~covered, return_indices=True)
        fill = ~covered & (dist <= padding)
        for v in out.values():
            v[fill] = v[ii[fill], jj[fill]]
    return out


def _map_report(out: dict[str, NDArray], covered: NDArray, settings: MapSettings, ao_distance: float,
                thickness_distance: float, hp: HighPoly) -> dict:
    """What each map needs to be read: ranges and the settings it was made with."""
    rep: dict = {}
    for name, v in out.items():
        entry: dict = {}
        if name in ("height", "curvature") and covered.any():
            vals = v[covered]
            entry["min"], entry["max"] = float(vals.min()), float(vals.max())
        if name in ("ao", "bent_normals"):
            entry.update(rays=settings.rays, distance=ao_distance, low_occludes=settings.ao_low)
        if name == "thickness":
            entry.update(rays=settings.rays, distance=thickness_distance)
        if name == "id":
            names = hp.names if settings.id_by == "mesh" else hp.materials
            entry.update(by=settings.id_by, names=list(names))
        rep[name] = entry
    return rep
