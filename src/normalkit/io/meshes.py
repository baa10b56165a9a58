"""Loading meshes by suffix: glTF/GLB with pygltflib, OBJ/PLY with trimesh's parsers."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..catalog import MESH_SUFFIXES
from ..errors import NormalkitError
from ..mesh import Mesh
from ..scene import Instance, Material, Scene
from .gltf import read_gltf


def _read_trimesh(path: Path) -> Scene:
    """OBJ / PLY through trimesh, keeping the file's normals (``process=False``; polygons are triangulated).

    OBJ and PLY put v = 0 at the bottom of the image; normalkit's meshes use glTF's top-left origin,
    so v becomes 1 - v here.
    """
    import trimesh

    if not path.is_file():
        raise NormalkitError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise NormalkitError(f"{path}: file is empty (0 bytes)")
    _precheck(path)
    try:
        ts = trimesh.load_scene(str(path), process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise NormalkitError(f"{path}: not a readable {path.suffix[1:].upper()} file ({type(exc).__name__}: {exc})") \
            from None
    try:  # trimesh computes attributes lazily: its errors for a damaged file can surface here too
        made = [(inst, node) for node in ts.graph.nodes_geometry if (inst := _instance(path, ts, node)) is not None]
        instances, nodes = [m[0] for m in made], [m[1] for m in made]
    except NormalkitError:
        raise
    except Exception as exc:
        raise NormalkitError(f"{path}: not a readable {path.suffix[1:].upper()} file ({type(exc).__name__}: {exc})") \
            from None
    if not instances:
        raise NormalkitError(f"{path}: holds no triangles")
    materials, images = ({}, []) if path.suffix.lower() != ".obj" else _obj_materials(path)
    if not materials:
        return Scene(instances=instances, materials=[Material(name="default")], path=str(path))
    order = list(materials)  # each part's material by the name trimesh gave it (its usemtl), else the default
    for inst, node in zip(instances, nodes, strict=True):
        used = getattr(getattr(ts.geometry[ts.graph[node][1]].visual, "material", None), "name", None)
        inst.mesh = inst.mesh.with_(material=order.index(used) if used in materials else len(order))
    return Scene(instances=instances, materials=[*materials.values(), Material(name="default")], images=images,
                 path=str(path))


def _obj_materials(path: Path):
    from .mtl import read_obj_materials

    return read_obj_materials(path)


def _instance(path: Path, ts, node) -> Instance | None:
    world, name = ts.graph[node]
    g = ts.geometry[name]
    if not hasattr(g, "faces") or len(g.faces) == 0:
        return None
    normals = np.asarray(g.vertex_normals) if "vertex_normals" in g._cache else None  # only the file's own
    uv = getattr(g.visual, "uv", None)
    ok = uv is not None and np.ndim(uv) == 2 and np.shape(uv)[1] >= 2 and len(uv) == len(g.vertices)
    uvs = [np.stack([uv[:, 0], 1.0 - uv[:, 1]], -1)] if ok and uv is not None else []
    if normals is not None and not (np.einsum("ij,ij->i", normals, normals) > 1e-12).all():
        raise NormalkitError(f"{path}: holds zero-length vertex normals; remove them to have them computed")
    try:
        mesh = Mesh(positions=g.vertices, faces=g.faces, normals=normals, uvs=uvs, material=0, name=str(name))
    except NormalkitError as exc:
        raise NormalkitError(f"{path}: {exc}") from None
    return Instance(mesh, np.asarray(world, float), (-1, -1), name=str(node))


def _precheck(path: Path) -> None:
    """What trimesh's parsers accept silently: OBJ face indices of 0 (they are 1-based; 0 wraps to the last
    vertex), and a PLY header whose element counts the data do not hold."""
    blob = path.read_bytes()
    if path.suffix.lower() == ".obj":
        for no, line in enumerate(blob.splitlines(), 1):
            if line[:2] in (b"f ", b"f\t") and any(t.split(b"/")[0] in (b"0", b"-0", b"+0") for t in line.split()[1:]):
                raise NormalkitError(f"{path}: line {no}: face index 0 (OBJ indices start at 1)")
    elif path.suffix.lower() == ".ply":
        end = blob.find(b"end_header")
        if blob[:3] != b"ply" or end < 0:
            raise NormalkitError(f"{path}: not a PLY file (no 'ply' ... 'end_header' header)")
        header = blob[:end].decode("latin-1").split("\n")
        counts: dict[str, int] = {}
        for text in header:
            parts = text.split()
            if len(parts) == 3 and parts[0] == "element":
                try:
                    counts[parts[1]] = int(parts[2])
                except ValueError:
                    raise NormalkitError(f"{path}: header: element count {parts[2]!r} is not a number") from None
        if any(c < 0 for c in counts.values()):
            raise NormalkitError(f"{path}: header: negative element count")
        ascii_data = len(header) > 1 and "ascii" in header[1]
        if ascii_data:
            rows = len([r for r in blob[end:].splitlines()[1:] if r.strip()])
            want = sum(counts.values())
            if rows != want:
                raise NormalkitError(f"{path}: header declares {want} rows of data "
                                     f"({', '.join(f'{v} {k}' for k, v in counts.items())}), the file has {rows}")


def _read_fbx(path: Path) -> Scene:
    from .fbx import read_fbx

    return read_fbx(path)


def _read_usd(path: Path) -> Scene:
    from .usd import read_usd

    return read_usd(path)


LOADERS: dict[str, Callable[[Path], Scene]] = {
    ".gltf": read_gltf, ".glb": read_gltf, ".obj": _read_trimesh, ".ply": _read_trimesh, ".fbx": _read_fbx,
    ".usd": _read_usd, ".usda": _read_usd, ".usdc": _read_usd, ".usdz": _read_usd,
}
assert set(LOADERS) == set(MESH_SUFFIXES), "the readers and the suffixes the help names differ"


def load_scene(path: str | os.PathLike) -> Scene:
    """Read a mesh file into a :class:`~normalkit.scene.Scene`; the suffix picks the parser."""
    p = Path(path)
    loader = LOADERS.get(p.suffix.lower())
    if loader is None:
        raise NormalkitError(f"{p}: unsupported mesh suffix {p.suffix!r}; expected one of {', '.join(LOADERS)}")
    scene = loader(p)
    if not scene.instances:
        raise NormalkitError(f"{p}: holds no meshes placed in its scene")
    return scene
