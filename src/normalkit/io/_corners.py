"""Meshes given per polygon corner, as FBX and USD give them, into normalkit meshes (normalkit.io.fbx, .usd).

``arrays`` holds, by key: ``pos_v`` (V, 3) positions and ``pos_i`` (one per corner) their indices; ``faces``
(F, 2) each polygon's first corner and corner count; ``fmat`` (F,) its material part (or empty); and for each
attribute ``X_v`` values with ``X_i`` one index per corner: ``nrm`` normals, ``col`` RGBA colours, ``uv{j}``
UV set j, ``tan{j}`` and ``bit{j}`` the tangent and binormal of set j.

The conventions of both formats, stated once here:

- UVs: v grows upward (OpenGL's, FBX's, USD's ``st``); glTF's grows downward: v' = 1 - v.
- Tangents: T with the binormal B that points along +v, which is the image's up, the direction glTF's
  bitangent takes too: TANGENT = (T made orthogonal to N, w = sign((N x T) . B)).
- Polygons are fanned, (b, b + i, b + i + 1); corners whose every attribute is bit-for-bit equal become one
  vertex (a 64-bit hash of the values, checked against the values).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import NormalkitError
from ..mesh import Mesh

MAX_CORNERS = 200_000_000  #: polygon corners in one mesh: beyond, refused (about 6 GB of attributes)


def corner_meshes(p: Path, name: str, arrays: dict, uv_sets: int, mat_index: list[int]) -> list[tuple[Mesh, int]]:
    """A mesh given per polygon corner (``arrays``: the module's keys) as normalkit meshes: polygons fanned
    into triangles, one mesh per material part (with its index), corners welded into vertices."""
    faces = arrays["faces"]  # (F, 2): first corner, corner count
    if len(faces) == 0:
        return []
    pos_i = arrays["pos_i"]
    corners = len(pos_i)
    if corners > MAX_CORNERS:
        raise NormalkitError(f"{p}: {corners} polygon corners; more than {MAX_CORNERS} is refused")
    begin, count = faces[:, 0], faces[:, 1]
    if (count < 0).any() or (begin < 0).any() or (begin + count > corners).any():
        raise NormalkitError(f"{p}: mesh {name!r}: polygon corners outside the index list")
    fmat = arrays["fmat"] if len(arrays["fmat"]) == len(faces) else np.zeros(len(faces), np.int64)
    # fan: polygon f with n corners gives triangles (b, b + i, b + i + 1), i = 1 .. n - 2
    tris_per = np.maximum(count - 2, 0)
    owner = np.repeat(np.arange(len(faces)), tris_per)
    step = np.arange(len(owner)) - np.repeat(np.cumsum(tris_per) - tris_per, tris_per) + 1
    tri = np.stack([begin[owner], begin[owner] + step, begin[owner] + step + 1], -1)  # (T, 3) corner indices
    attrs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    keys = ["nrm", "col"] + [f"{a}{j}" for j in range(uv_sets) for a in ("uv", "tan", "bit")]
    for key in keys:
        if f"{key}_i" in arrays:
            attrs[key] = (arrays[f"{key}_v"], arrays[f"{key}_i"])
    if pos_i.min() < 0 or pos_i.max() >= len(arrays["pos_v"]):
        raise NormalkitError(f"{p}: mesh {name!r}: vertex indices outside its vertices")
    fields = [(arrays["pos_v"], pos_i)]
    for values, index in attrs.values():
        if len(index) != corners or (len(index) and (index.min() < 0 or index.max() >= len(values))):
            raise NormalkitError(f"{p}: mesh {name!r}: an attribute's indices do not fit its values")
        fields.append((values, index))
    corner_key = _corner_keys(fields, corners)
    out = []
    for part in np.unique(fmat[owner]) if len(owner) else []:
        sel = tri[fmat[owner] == part]
        mask = np.zeros(corners, bool)
        mask[sel] = True
        used = np.nonzero(mask)[0]
        ids = corner_key[used]  # corners whose every attribute is equal share an id: one vertex each
        present = np.zeros(int(corner_key.max()) + 1, bool)
        present[ids] = True
        dense = np.cumsum(present) - 1
        corner_of = np.empty(int(present.sum()), np.int64)
        corner_of[dense[ids[::-1]]] = used[::-1]  # each vertex's first corner (in file order)
        remap = np.empty(corners, np.int64)
        remap[used] = dense[ids]
        mesh = _mesh(name, uv_sets, arrays, attrs, corner_of, remap[sel], part, mat_index)
        out.append((mesh, int(part)))
    return out


def _hash_rows(values: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row's float64 bits (splitmix64 steps over the components)."""
    v = np.ascontiguousarray(values, np.float64).view(np.uint64).reshape(len(values), -1)  # float32 exactly
    h = np.full(len(v), 0x9E3779B97F4A7C15, np.uint64)
    with np.errstate(over="ignore"):
        for c in range(v.shape[1]):
            h ^= v[:, c] + np.uint64(0x9E3779B97F4A7C15) + (h << np.uint64(6)) + (h >> np.uint64(2))
            h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            h ^= h >> np.uint64(31)
    return h


def _corner_keys(fields: list[tuple[np.ndarray, np.ndarray]], corners: int) -> np.ndarray:
    """Per polygon corner an id that is equal exactly where all its attributes' values are equal: a hash of
    the values, checked against the values (a hash collision, never seen, falls back to exact ids)."""
    key = np.zeros(corners, np.uint64)
    with np.errstate(over="ignore"):
        for values, index in fields:
            key = key * np.uint64(0x100000001B3) ^ _hash_rows(values)[index]
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    starts = np.concatenate([[True], sorted_key[1:] != sorted_key[:-1]])
    group = np.cumsum(starts) - 1
    inverse = np.empty(corners, np.int64)
    inverse[order] = group
    rep = order[starts]  # the first corner (in file order) of each group
    if all(_same_rows(np.ascontiguousarray(values), index, rep[inverse]) for values, index in fields):
        return inverse
    exact = np.stack([_exact_ids(values)[index] for values, index in fields], -1)  # pragma: no cover
    return np.unique(exact, axis=0, return_inverse=True)[1].reshape(-1)  # pragma: no cover


def _same_rows(values: np.ndarray, index: np.ndarray, rep: np.ndarray) -> bool:
    """True when every corner's values equal those of its group's first corner ``rep`` (the hash's check). In
    NumPy, not numba: loading a compiled kernel costs a fresh process about 1 s, the check 0.1 s."""
    a, b = index, index[rep]
    differ = a != b  # corners that point at the same value row are equal already
    return bool(np.array_equal(values[a[differ]], values[b[differ]]))


def _exact_ids(values: np.ndarray) -> np.ndarray:  # pragma: no cover - the collision fall-back
    v = np.ascontiguousarray(values, np.float64)
    return np.unique(v.view(np.dtype((np.void, v.dtype.itemsize * v.shape[1]))).reshape(-1), return_inverse=True)[1]


def _mesh(name, uv_sets, arrays, attrs, corner_of, faces, part, mat_index) -> Mesh:
    def at(name: str) -> np.ndarray:
        values, index = attrs[name]
        return values[index[corner_of]]

    pos = arrays["pos_v"][arrays["pos_i"][corner_of]]
    normals = None
    if "nrm" in attrs:
        normals = at("nrm")
        ln = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(ln > 1e-12, normals / np.maximum(ln, 1e-30), 0.0)
        if not (ln > 1e-12).all():
            normals = None  # zero normals: computed instead, as for glTF files that hold them
    uvs = []
    for j in range(uv_sets):
        if f"uv{j}" in attrs:
            uv = at(f"uv{j}")
            uvs.append(np.stack([uv[:, 0], 1.0 - uv[:, 1]], -1))
    tangents = None
    if normals is not None and "tan0" in attrs and "bit0" in attrs:
        t, b = at("tan0"), at("bit0")
        t = t - normals * np.einsum("ij,ij->i", t, normals)[:, None]
        ln = np.linalg.norm(t, axis=1, keepdims=True)
        bad = ln[:, 0] <= 1e-12  # a corner of a triangle without UV area: any tangent across its normal
        if bad.any():
            axis = np.where(np.abs(normals[bad, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
            t[bad] = np.cross(normals[bad], axis)
            ln[bad] = np.linalg.norm(t[bad], axis=1, keepdims=True)
        w = np.where(np.einsum("ij,ij->i", np.cross(normals, t), b) < 0, -1.0, 1.0)
        tangents = np.concatenate([t / ln, w[:, None]], 1)
    colors = None
    if "col" in attrs:
        colors = at("col")
    mi = mat_index[part] if 0 <= part < len(mat_index) else None
    return Mesh(positions=pos, faces=faces, normals=normals, uvs=uvs, tangents=tangents, material=mi,
                name=name + (f" part {part}" if len(mat_index) > 1 else ""), colors=colors)
