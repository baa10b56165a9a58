"""Tangent frames computed when a model is loaded: Lengyel's method and MikkTSpace.

``compute_tangents(mesh)`` is the one entry point; it returns a new mesh with ``tangents`` (n, 4) and
a report. MikkTSpace works per face corner and then welds equal (P, N, UVs, T, w) into a new index
buffer (docs/conventions.md: never averaged over an existing index list); Lengyel accumulates over the mesh's
own index list, as the lecture's listing does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..conventions import mikktspace_uv
from ..errors import NormalkitError
from ..mesh import Mesh, vertex_normals
from .lengyel import lengyel_tangents
from .mikktspace import mikktspace_corners, mikktspace_indexed
from .weld import weld

METHODS = ("mikktspace", "lengyel")


@dataclass
class TangentReport:
    method: str
    vertices_in: int
    vertices_out: int
    triangles: int
    degenerate_triangles: int
    negative_w_corners: int  #: face corners whose handedness w is -1 (mirrored UVs)
    seconds: float
    zero_tangents_replaced: int = 0  #: corners where MikkTSpace gives (0, 0, 0) (no UV area): made unit
    notes: list[str] = field(default_factory=list)  #: e.g. "normals were missing: computed"

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def compute_tangents(mesh: Mesh, *, method: str = "mikktspace", uv_set: int = 0) -> tuple[Mesh, TangentReport]:
    """Tangents for ``mesh`` from UV set ``uv_set``; returns (new mesh, report).

    Missing normals are computed (angle-weighted) and the report says so; missing UVs are an error.
    """
    if method not in METHODS:
        raise NormalkitError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    where = f"mesh {mesh.name!r}" if mesh.name else "mesh"
    if len(mesh.uvs) <= uv_set:
        raise NormalkitError(f"{where}: tangents need texture coordinates (UV set {uv_set}), and it has "
                             f"{len(mesh.uvs)} UV set(s)")
    if len(mesh.faces) == 0:
        raise NormalkitError(f"{where}: has no triangles")
    t0 = time.perf_counter()
    notes = []
    if mesh.normals is None:
        mesh = mesh.with_(normals=vertex_normals(mesh.positions, mesh.faces))
        notes.append("normals were missing: computed angle-weighted vertex normals")
    assert mesh.normals is not None
    uv = mesh.uvs[uv_set]
    replaced = 0
    if method == "lengyel":
        tangents = lengyel_tangents(mesh.positions, mesh.normals, uv, mesh.faces)
        out = mesh.with_(tangents=tangents)
        degenerate = int(_degenerate_uv_count(mesh))
        negative = int((tangents[mesh.faces][..., 3] < 0).sum())
    else:
        corner_t, degenerate = mikktspace_indexed(mesh.positions, mesh.normals, mikktspace_uv(uv), mesh.faces)
        replaced = _make_unit(corner_t, mesh.normals[mesh.faces.reshape(-1)])
        if replaced:
            notes.append(f"{replaced} corner(s) had no UV area around them: zero tangent replaced by a unit one")
        out = _weld_with_tangents(mesh, mesh.faces.reshape(-1), corner_t)
        negative = int((corner_t[:, 3] < 0).sum())
    report = TangentReport(method, len(mesh.positions), len(out.positions), len(mesh.faces), degenerate, negative,
                           time.perf_counter() - t0, replaced if method == "mikktspace" else 0, notes)
    return out, report


def _make_unit(t: np.ndarray, n: np.ndarray) -> int:
    """Where the reference leaves a zero tangent, put a unit vector perpendicular to the normal (glTF
    requires unit tangents; a map cannot vary where the UVs have no area). Returns how many."""
    bad = np.einsum("ij,ij->i", t[:, :3], t[:, :3]) < 0.25
    if bad.any():
        nb = n[bad].astype(np.float64)
        axis = np.where(np.abs(nb[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
        perp = axis - nb * np.einsum("ij,ij->i", axis, nb)[:, None]
        t[bad, :3] = perp / np.linalg.norm(perp, axis=1, keepdims=True)
    return int(bad.sum())


def _degenerate_uv_count(mesh: Mesh) -> int:
    assert mesh.uv is not None
    uv = mesh.uv[mesh.faces].astype(np.float64)
    d1, d2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    return int((np.abs(d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]) < 1e-20).sum())


def _weld_with_tangents(mesh: Mesh, corner_vertex: np.ndarray, corner_t: np.ndarray) -> Mesh:
    assert mesh.normals is not None
    """New vertices: one per distinct (source vertex, T, w); the source vertex stands for (P, N, UVs)."""
    # Corners of one source vertex share P, N and UVs, so welding (vertex id, T, w) is welding
    # (P, N, UVs, T, w), except that vertices the input already duplicated stay apart (as they were).
    # The id goes in as two float32 columns, each below 2**20 and so exact.
    cv = corner_vertex.astype(np.int64)
    hi, lo = (cv >> 20).astype(np.float32), (cv & 0xFFFFF).astype(np.float32)
    key = np.concatenate([hi[:, None], lo[:, None], corner_t], axis=1)
    ids, first = weld(key)
    src = corner_vertex[first]
    return Mesh(positions=mesh.positions[src], faces=ids.reshape(-1, 3), normals=mesh.normals[src],
                uvs=[uv[src] for uv in mesh.uvs], tangents=corner_t[first], material=mesh.material, name=mesh.name,
                colors=None if mesh.colors is None else mesh.colors[src])


__all__ = ["METHODS", "TangentReport", "compute_tangents", "lengyel_tangents", "mikktspace_corners",
           "mikktspace_indexed", "weld"]
