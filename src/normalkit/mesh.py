"""The Mesh data object and the primitives of the lecture's scenes (no GL, no files).

UV convention (the glTF one, stated once in :mod:`normalkit.conventions`): (0, 0) is the top-left of
the image and v grows downward, so an image uploaded row 0 first is sampled without flips. The
tangent-space V axis (toward the image top) is therefore 1 - v.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .errors import NormalkitError

#: Largest coordinate accepted: the cross product of two edges (~ coordinate²) stays finite in float32.
MAX_COORDINATE = 1e18
#: Smallest extent (bounding-box diagonal) accepted for a mesh that is not a single point.
MIN_EXTENT = 1e-15


def _as(a, dtype, shape_tail: tuple[int, ...], name: str, where: str) -> NDArray:
    arr = np.ascontiguousarray(a, dtype=dtype)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(n, " + ", ".join(map(str, shape_tail)) + ")"
        raise NormalkitError(f"{where}{name}: expected shape {want}, got {np.shape(a)}")
    if np.issubdtype(arr.dtype, np.floating) and not np.isfinite(arr).all():
        bad = int(arr.size - np.count_nonzero(np.isfinite(arr)))
        raise NormalkitError(f"{where}{name}: holds {bad} NaN or inf values")
    return arr


@dataclass
class Mesh:
    """A triangle mesh with per-vertex attributes, validated on construction.

    positions : (n, 3) float32
    faces : (m, 3) int32, counter-clockwise triangles indexing the vertices
    normals : (n, 3) float32 unit vectors, or None
    uvs : list of (n, 2) float32 texture-coordinate sets (glTF convention), may be empty
    tangents : (n, 4) float32, xyz unit, w = +1 or -1 (B = w * cross(N, T)), or None
    colors : (n, 4) float32 linear RGBA vertex colours (glTF COLOR_0), or None
    material : index into the owning scene's materials, or None
    """

    positions: NDArray
    faces: NDArray
    normals: NDArray | None = None
    uvs: list[NDArray] = field(default_factory=list)
    tangents: NDArray | None = None
    material: int | None = None
    name: str = ""
    colors: NDArray | None = None

    def __post_init__(self) -> None:
        where = f"mesh {self.name!r}: " if self.name else "mesh: "
        self.positions = _as(self.positions, np.float32, (3,), "positions", where)
        if len(self.positions):
            span = float(np.linalg.norm(self.positions.max(axis=0).astype(np.float64) - self.positions.min(axis=0)))
            if np.abs(self.positions).max() > MAX_COORDINATE:
                raise NormalkitError(f"{where}positions: coordinates reach {np.abs(self.positions).max():.3g}; at "
                                     f"most {MAX_COORDINATE:g} (float32 products of edges must stay finite)")
            if 0 < span < MIN_EXTENT:
                raise NormalkitError(f"{where}positions: the mesh spans {span:.3g} units; at least {MIN_EXTENT:g} "
                                     "(float32 products of smaller edges underflow to zero): scale it up")
        self.faces = _as(self.faces, np.int64, (3,), "faces", where).astype(np.int32)
        n = len(self.positions)
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= n):
            raise NormalkitError(f"{where}faces: indices must lie in [0, {n}), found "
                                 f"[{int(self.faces.min())}, {int(self.faces.max())}]")
        if self.normals is not None:
            self.normals = _as(self.normals, np.float32, (3,), "normals", where)
        self.uvs = [_as(uv, np.float32, (2,), f"uvs[{i}]", where) for i, uv in enumerate(self.uvs)]
        if self.tangents is not None:
            self.tangents = _as(self.tangents, np.float32, (4,), "tangents", where)
        if self.colors is not None:
            self.colors = _as(self.colors, np.float32, (4,), "colors", where)
        for attr, arr in (("normals", self.normals), ("tangents", self.tangents), ("colors", self.colors),
                          *((f"uvs[{i}]", uv) for i, uv in enumerate(self.uvs))):
            if arr is not None and len(arr) != n:
                raise NormalkitError(f"{where}{attr}: {len(arr)} rows for {n} vertices")

    @property
    def uv(self) -> NDArray | None:
        """The first UV set (TEXCOORD_0), or None."""
        return self.uvs[0] if self.uvs else None

    def with_(self, **changes) -> Mesh:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def transformed(self, world: NDArray) -> Mesh:
        """This mesh moved by a 4x4 world matrix, as the renderer's vertex stage moves it: positions by the
        matrix, normals by its inverse-transpose (renormalised), tangents by its 3x3 part with w flipped
        when the matrix mirrors. Triangles of a mirroring matrix are re-wound to stay counter-clockwise."""
        m = np.asarray(world, float)
        if np.allclose(m, np.eye(4)):
            return self
        a = m[:3, :3]
        det = float(np.linalg.det(a))
        if abs(det) < 1e-30:
            raise NormalkitError(f"mesh {self.name!r}: its world matrix is singular")
        pos = self.positions @ a.T + m[:3, 3]
        nrm = None
        if self.normals is not None:
            nrm = self.normals @ np.linalg.inv(a)
            nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
        tan = None
        if self.tangents is not None:
            t = self.tangents[:, :3] @ a.T
            t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-30)
            tan = np.concatenate([t, self.tangents[:, 3:] * np.sign(det)], axis=1)
        faces = self.faces if det > 0 else self.faces[:, ::-1]
        return self.with_(positions=pos, normals=nrm, tangents=tan, faces=faces)

    def corners(self, attribute: NDArray) -> NDArray:
        """Per-face-corner copy of a per-vertex attribute: (m, 3, k)."""
        return attribute[self.faces]

    def bounds(self) -> NDArray:
        """(2, 3) float32: min and max corner."""
        if len(self.positions) == 0:
            return np.zeros((2, 3), np.float32)
        return np.stack([self.positions.min(axis=0), self.positions.max(axis=0)])


# ---------------------------------------------------------------- normals
def face_normals(positions: NDArray, faces: NDArray) -> NDArray:
    """Unit normals (m, 3) of counter-clockwise triangles; degenerate ones are (0, 0, 0)."""
    p = positions[faces].astype(np.float64)
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0).astype(np.float32)


def vertex_normals(positions: NDArray, faces: NDArray) -> NDArray:
    """Angle-weighted vertex normals (Thürmer & Wüthrich): each face adds its normal times the corner angle."""
    p = positions[faces].astype(np.float64)
    fn = face_normals(positions, faces).astype(np.float64)
    acc = np.zeros((len(positions), 3))
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        w = np.arccos(np.clip(cos, -1, 1))[:, None] * fn
        for c in range(3):
            acc[:, c] += np.bincount(faces[:, k], weights=w[:, c], minlength=len(positions))
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    out = np.divide(acc, length, out=np.zeros_like(acc), where=length > 0)
    out[length[:, 0] == 0] = (0, 0, 1)
    return out.astype(np.float32)


# ---------------------------------------------------------------- primitives
def uv_sphere(rows: int = 32, columns: int = 64, *, radius: float = 1.0) -> Mesh:
    """A UV sphere around the origin, poles on ±Y, u around (+X -> -Z ...), v from the top pole down.

    The seam column is duplicated (u = 0 and u = 1), and so are the pole vertices per column, so every
    vertex has one UV. Normals are the unit positions (analytic). Triangles: 2 * rows * columns minus
    the degenerate pole triangles, which are left out.
    """
    if rows < 2 or columns < 3:
        raise NormalkitError(f"uv_sphere: needs rows >= 2 and columns >= 3, got {rows}, {columns}")
    v = np.linspace(0.0, 1.0, rows + 1)
    u = np.linspace(0.0, 1.0, columns + 1)
    theta = v * np.pi  # from +Y down
    phi = u * 2 * np.pi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    x = st * np.cos(phi)[None, :]
    z = -st * np.sin(phi)[None, :]
    y = np.broadcast_to(ct, x.shape)
    normals = np.stack([x, y, z], -1).reshape(-1, 3)
    uvs = np.stack(np.meshgrid(u, v), -1).reshape(-1, 2)
    idx = np.arange((rows + 1) * (columns + 1)).reshape(rows + 1, columns + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    t1 = np.stack([a, b, c], -1)[:-1]  # b and c meet at the south pole in the last row: left out
    t2 = np.stack([a, c, d], -1)[1:]  # a and d meet at the north pole in the first row: left out
    faces = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])
    return Mesh(positions=normals * radius, faces=faces, normals=normals, uvs=[uvs], name="uv_sphere")


def plane(width: float = 2.0, height: float = 2.0, *, uv_scale: tuple[float, float] = (1.0, 1.0),
          segments: tuple[int, int] = (1, 1)) -> Mesh:
    """A rectangle in the XY plane facing +Z; u along +X, the image top toward +Y.

    ``uv_scale`` repeats the texture (the lecture's "three times longer wall": scale the UVs, keep
    two triangles). With segments (1, 1) it is exactly two triangles.
    """
    sx, sy = segments
    xs = np.linspace(-width / 2, width / 2, sx + 1)
    ys = np.linspace(-height / 2, height / 2, sy + 1)
    gx, gy = np.meshgrid(xs, ys)
    pos = np.stack([gx, gy, np.zeros_like(gx)], -1).reshape(-1, 3)
    u = (gx - xs[0]) / width * uv_scale[0]
    v = (ys[-1] - gy) / height * uv_scale[1]  # glTF: v grows downward from the image top
    idx = np.arange((sx + 1) * (sy + 1)).reshape(sy + 1, sx + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    normals = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    return Mesh(positions=pos, faces=faces, normals=normals, uvs=[np.stack([u, v], -1).reshape(-1, 2)], name="plane")


# each cube face: normal, tangent (image right) and bitangent (image up), all axis-aligned
_CUBE_FACES = (
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
)


def cube(size: float = 2.0, *, atlas: bool = False) -> Mesh:
    """A cube of 24 vertices with hard edges. Every face shows the whole image (one UV island per face,
    all on top of each other), or with ``atlas`` each face gets its own cell of a 3 x 2 layout (with gaps),
    the layout a bake needs."""
    pos, nrm, uvs, faces = [], [], [], []
    h = size / 2
    for k, axes in enumerate(_CUBE_FACES):
        n, t, b = (np.array(x, float) for x in axes)
        for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pos.append(h * (n + du * t + dv * b))
            nrm.append(n)
            u, v = (du + 1) / 2, (1 - dv) / 2
            if atlas:  # cell (k % 3, k // 3) of a 3 x 2 grid, 6 % margins
                u, v = (k % 3 + 0.06 + 0.88 * u) / 3, (k // 3 + 0.06 + 0.88 * v) / 2
            uvs.append((u, v))
        o = 4 * k
        faces += [(o, o + 1, o + 2), (o, o + 2, o + 3)]
    return Mesh(positions=np.array(pos), faces=np.array(faces), normals=np.array(nrm), uvs=[np.array(uvs)], name="cube")


Vec3 = NDArray | tuple[float, float, float]


def box(lo: Vec3, hi: Vec3, *, uv_rect: tuple[float, float, float, float] | None = None) -> Mesh:
    """An axis-aligned box (24 vertices). ``uv_rect`` (u0, v0, u1, v1) maps every face to that part of the image."""
    m = cube(1.0)
    lo_, hi_ = np.asarray(lo, float), np.asarray(hi, float)
    pos = lo_ + (m.positions + 0.5) * (hi_ - lo_)
    uv = m.uvs[0]
    if uv_rect is not None:
        u0, v0, u1, v1 = uv_rect
        uv = np.stack([u0 + uv[:, 0] * (u1 - u0), v0 + uv[:, 1] * (v1 - v0)], -1)
    return Mesh(positions=pos, faces=m.faces, normals=m.normals, uvs=[uv], name="box")


def merge(meshes: list[Mesh], *, name: str = "") -> Mesh:
    """Concatenate meshes that all have (or all lack) normals, UV set 0 and tangents."""
    if not meshes:
        raise NormalkitError("merge: no meshes given")
    offsets = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    def cat(get):
        parts = [get(m) for m in meshes]
        return None if any(p is None for p in parts) else np.concatenate(parts)
    uv = cat(lambda m: m.uv)
    return Mesh(positions=np.concatenate([m.positions for m in meshes]),
                faces=np.concatenate([m.faces + o for m, o in zip(meshes, offsets, strict=True)]),
                normals=cat(lambda m: m.normals), uvs=[] if uv is None else [uv],
                tangents=cat(lambda m: m.tangents), name=name)


def brick_wall_geometry(width: float = 2.0, height: float = 2.0, *, rows: int = 8, columns: int = 4,
                        mortar: float = 0.12, depth: float = 0.04, repeat: int = 1) -> Mesh:
    """The lecture's "actual geometry per brick": every brick a box standing out of a mortar plane.

    Uses the same layout as :func:`normalkit.textures.bricks`, so its silhouette matches the normal-mapped
    two-triangle wall. ``repeat`` makes the wall that many times longer (and the triangle count grows
    with it, as the lecture says).
    """
    from .textures import brick_layout

    layout = brick_layout(rows, columns, mortar)
    parts = []
    w_total = width * repeat
    for r in range(repeat):
        x0 = -w_total / 2 + r * width
        back = plane(width, height)
        back.positions[:, 0] += x0 + width / 2
        back.uvs[0][:] = np.clip(back.uvs[0], 0, 1)
        parts.append(back)
        for u0, v0, u1, v1 in layout.rects:  # v up in the layout
            lo = (x0 + u0 * width, -height / 2 + v0 * height, 0.0)
            hi = (x0 + u1 * width, -height / 2 + v1 * height, depth)
            parts.append(box(lo, hi, uv_rect=(u0, 1 - v1, u1, 1 - v0)))
    return merge(parts, name="brick_wall_geometry")


def torus(major: float = 1.0, minor: float = 0.35, *, rings: int = 48, sides: int = 24) -> Mesh:
    """A torus around +Y; u along the ring, v around the tube; seams duplicated."""
    u = np.linspace(0, 1, rings + 1)
    v = np.linspace(0, 1, sides + 1)
    a, b = np.meshgrid(u * 2 * np.pi, v * 2 * np.pi)
    centre = np.stack([np.cos(a), np.zeros_like(a), -np.sin(a)], -1)
    n = centre * np.cos(b)[..., None] + np.array([0, 1, 0]) * np.sin(b)[..., None]
    pos = centre * major + n * minor
    idx = np.arange((rings + 1) * (sides + 1)).reshape(sides + 1, rings + 1)
    p, q, r, s = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([p, q, r], -1).reshape(-1, 3), np.stack([p, r, s], -1).reshape(-1, 3)])
    uvs = np.stack(np.meshgrid(u, v), -1).reshape(-1, 2)
    return Mesh(positions=pos.reshape(-1, 3), faces=faces, normals=n.reshape(-1, 3), uvs=[uvs], name="torus")
