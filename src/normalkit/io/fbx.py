"""FBX (binary and ASCII) into a :class:`~normalkit.scene.Scene`, through ufbx in a child process
(:mod:`normalkit.io._fbx_child` says why).

What is read, and how it maps to glTF's conventions (docs/conventions.md, "FBX"):

- ufbx converts the file's axes and units to glTF's: right-handed, +Y up, metres (an FBX from Maya in
  centimetres, or from Max with +Z up, lands where the same model's glTF would).
- Polygons are fanned into triangles; each material of a mesh becomes a primitive; a node placing a mesh is an
  instance with its geometry-to-world matrix (pivots, geometric transforms and all), named by the node.
- Attributes are per polygon corner in FBX; corners with the same position, normal, UVs, tangent frame and colour
  become one vertex. UVs: FBX's v grows upward, glTF's downward: v' = 1 - v. Every UV set is kept, in order.
- Tangents and binormals the file holds (Blender's exporter writes MikkTSpace ones with "Tangent Space") become
  glTF TANGENT with w = sign((N x T) . B): B is the binormal along +v in FBX's UVs, which is the image's up, the
  direction glTF's bitangent takes too.
- Materials: the name, the base colour and its texture (FBX's texture replaces the colour: a textured base
  colour has glTF factor 1), the normal map (Maya's and Max's "NormalMap" slot
  too), roughness and metalness; textures embedded in the file are read from it, external ones from the model's
  folder only (a path that leaves it is refused).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..errors import NormalkitError
from ..mesh import Mesh
from ..scene import ImageData, Instance, Material, Scene, TextureRef

CHILD_SECONDS = 600  #: the longest a file may take to parse
#: the child's address space: this many bytes per byte of the file, at least CHILD_MIN_BYTES (a file whose
#: counts promise more than it holds fails to allocate there and is refused, the caller's memory untouched)
CHILD_BYTES_PER_FILE_BYTE = 64
CHILD_MIN_BYTES = 2 << 30
MAX_CORNERS = 200_000_000  #: polygon corners in one file: beyond, refused (about 6 GB of attributes)


def read_fbx(path: Path) -> Scene:
    p = Path(path)
    if not p.is_file():
        raise NormalkitError(f"{p}: no such file")
    try:
        import ufbx  # noqa: F401 - checked here, used in the child
    except ImportError:
        raise NormalkitError(f"{p}: reading FBX needs ufbx (pip install ufbx)") from None
    with tempfile.TemporaryDirectory(prefix="normalkit-fbx-") as tmp:
        out = os.path.join(tmp, "fbx")
        try:
            limit = max(CHILD_MIN_BYTES, CHILD_BYTES_PER_FILE_BYTE * p.stat().st_size)
            res = subprocess.run([sys.executable, "-m", "normalkit.io._fbx_child", str(p), out],
                                 capture_output=True, timeout=CHILD_SECONDS, preexec_fn=lambda: _limit_memory(limit),
                                 env={**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
        except subprocess.TimeoutExpired:
            raise NormalkitError(f"{p}: parsing took longer than {CHILD_SECONDS} s; refused") from None
        meta_path = Path(out + ".json")
        if not meta_path.is_file():
            how = f"signal {-res.returncode}" if res.returncode < 0 else f"status {res.returncode}"
            raise NormalkitError(f"{p}: the FBX reader (ufbx) stopped on this file ({how}); is it a damaged FBX?")
        meta = json.loads(meta_path.read_text())
        if "error" in meta:
            reason = str(meta["error"]).splitlines()[0][:300]
            raise NormalkitError(f"{p}: not a readable FBX file ({reason})")
        with np.load(out + ".npz") as npz:
            arrays = {k: npz[k] for k in npz.files}
    return _scene(p, meta, arrays)


def _limit_memory(limit: int) -> None:
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))


def _scene(p: Path, meta: dict, arrays: dict) -> Scene:
    images: list[ImageData] = []
    image_of: dict[str, int] = {}

    def image(ref: dict | None) -> int | None:
        if ref is None:
            return None
        key = str(ref["texture"])
        if key not in image_of:
            tex = meta["textures"][key]
            data = arrays.get(f"tex{key}")
            if data is not None:
                blob = data.tobytes()
            else:
                blob = _external(p, tex)
                if blob is None:
                    return None
            image_of[key] = len(images)
            images.append(ImageData(blob, _mime(blob), tex.get("name", "")))
        return image_of[key]

    materials: list[Material] = []
    instances: list[Instance] = []
    made: dict[str, list[tuple[Mesh, int]]] = {}
    for mesh_key, info in meta["meshes"].items():
        mat_index = []
        sets = [s["name"] for s in info["uv_sets"]]
        for m in info["materials"]:
            nt = m.get("normal_texture")
            uv_name = meta["textures"][str(nt["texture"])].get("uv_set", "") if nt else ""
            normal = image(nt)
            base = image(m.get("base_texture"))
            mat_index.append(len(materials))
            # FBX: a texture on a slot replaces its colour (glTF multiplies them): a textured slot's factor is 1
            factor = [1.0, 1.0, 1.0, m["base_color"][3]] if base is not None else m["base_color"]
            materials.append(Material(
                name=m["name"], base_color=tuple(factor),  # type: ignore[arg-type]
                base_color_texture=None if base is None else TextureRef(base),
                normal_texture=None if normal is None else TextureRef(
                    normal, texcoord=sets.index(uv_name) if uv_name in sets else 0),
                roughness=float(np.clip(m["roughness"], 0, 1)), metallic=float(np.clip(m["metallic"], 0, 1))))
        made[mesh_key] = _primitives(p, f"m{mesh_key}", info, arrays, mat_index)
    for node in meta["nodes"]:
        if not node.get("visible", True):
            continue
        world = np.asarray(node["world"], np.float64)
        for mesh, part in made[str(node["mesh"])]:
            instances.append(Instance(mesh, world, (int(node["mesh"]), part), name=node["name"]))
    if not instances:
        raise NormalkitError(f"{p}: holds no triangles")
    return Scene(instances=instances, materials=materials or [Material(name="default")], images=images, path=str(p))


def _external(p: Path, tex: dict) -> bytes | None:
    """A texture the FBX names but does not hold: read from the model's folder only (refused outside it)."""
    rel = tex.get("relative_filename") or ""
    if not rel:
        return None
    folder = p.resolve().parent
    target = (folder / rel.replace("\\", "/")).resolve()
    if folder not in target.parents:
        raise NormalkitError(f"{p}: texture {rel[:80]!r}: outside the model's folder; refused")
    return target.read_bytes() if target.is_file() else None


def _mime(blob: bytes) -> str:
    if blob.startswith(b"\x89PNG"):
        return "image/png"
    if blob.startswith(b"\xff\xd8"):
        return "image/jpeg"
    return "application/octet-stream"


def _primitives(p: Path, k: str, info: dict, arrays: dict, mat_index: list[int]) -> list[tuple[Mesh, int]]:
    """The mesh's polygons fanned into triangles, split by material, corners welded into vertices."""
    faces = arrays[k + "_faces"]  # (F, 2): first corner, corner count
    if len(faces) == 0:
        return []
    pos_i = arrays[k + "_pos_i"]
    corners = len(pos_i)
    if corners > MAX_CORNERS:
        raise NormalkitError(f"{p}: {corners} polygon corners; more than {MAX_CORNERS} is refused")
    begin, count = faces[:, 0], faces[:, 1]
    if (count < 0).any() or (begin < 0).any() or (begin + count > corners).any():
        raise NormalkitError(f"{p}: mesh {info['name']!r}: polygon corners outside the index list")
    fmat = arrays[k + "_fmat"] if len(arrays[k + "_fmat"]) == len(faces) else np.zeros(len(faces), np.int64)
    # fan: polygon f with n corners gives triangles (b, b + i, b + i + 1), i = 1 .. n - 2
    tris_per = np.maximum(count - 2, 0)
    owner = np.repeat(np.arange(len(faces)), tris_per)
    step = np.arange(len(owner)) - np.repeat(np.cumsum(tris_per) - tris_per, tris_per) + 1
    tri = np.stack([begin[owner], begin[owner] + step, begin[owner] + step + 1], -1)  # (T, 3) corner indices
    attrs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name in ("nrm", "col"):
        if k + f"_{name}_i" in arrays:
            attrs[name] = (arrays[k + f"_{name}_v"], arrays[k + f"_{name}_i"])
    for j in range(len(info["uv_sets"])):
        for name in ("uv", "tan", "bit"):
            if k + f"_{name}{j}_i" in arrays:
                attrs[f"{name}{j}"] = (arrays[k + f"_{name}{j}_v"], arrays[k + f"_{name}{j}_i"])
    if pos_i.min() < 0 or pos_i.max() >= len(arrays[k + "_pos_v"]):
        raise NormalkitError(f"{p}: mesh {info['name']!r}: vertex indices outside its vertices")
    fields = [(arrays[k + "_pos_v"], pos_i)]
    for values, index in attrs.values():
        if len(index) != corners or (len(index) and (index.min() < 0 or index.max() >= len(values))):
            raise NormalkitError(f"{p}: mesh {info['name']!r}: an attribute's indices do not fit its values")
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
        mesh = _mesh(info, arrays, k, attrs, corner_of, remap[sel], part, mat_index)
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
    from ._weld import same_rows

    return bool(same_rows(values, np.ascontiguousarray(index, np.int64), np.ascontiguousarray(rep, np.int64)))


def _exact_ids(values: np.ndarray) -> np.ndarray:  # pragma: no cover - the collision fall-back
    v = np.ascontiguousarray(values, np.float64)
    return np.unique(v.view(np.dtype((np.void, v.dtype.itemsize * v.shape[1]))).reshape(-1), return_inverse=True)[1]


def _mesh(info, arrays, k, attrs, corner_of, faces, part, mat_index) -> Mesh:
    def at(name: str) -> np.ndarray:
        values, index = attrs[name]
        return values[index[corner_of]]

    pos = arrays[k + "_pos_v"][arrays[k + "_pos_i"][corner_of]]
    normals = None
    if "nrm" in attrs:
        normals = at("nrm")
        ln = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(ln > 1e-12, normals / np.maximum(ln, 1e-30), 0.0)
        if not (ln > 1e-12).all():
            normals = None  # zero normals: computed instead, as for glTF files that hold them
    uvs = []
    for j in range(len(info["uv_sets"])):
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
    name = info["name"] + (f" part {part}" if len(mat_index) > 1 else "")
    return Mesh(positions=pos, faces=faces, normals=normals, uvs=uvs, tangents=tangents, material=mi, name=name,
                colors=colors)
