"""Loading meshes by suffix: glTF/GLB with pygltflib, OBJ/PLY with trimesh's parsers."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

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
    try:
        ts = trimesh.load_scene(str(path), process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise NormalkitError(f"{path}: not a readable {path.suffix[1:].upper()} file ({type(exc).__name__}: {exc})") \
            from None
    instances = []
    for node in ts.graph.nodes_geometry:
        world, name = ts.graph[node]
        g = ts.geometry[name]
        if not hasattr(g, "faces") or len(g.faces) == 0:
            continue
        normals = np.asarray(g.vertex_normals) if "vertex_normals" in g._cache else None  # only the file's own
        uv = getattr(g.visual, "uv", None)
        uvs = [] if uv is None or len(uv) != len(g.vertices) else [np.stack([uv[:, 0], 1.0 - uv[:, 1]], -1)]
        mesh = Mesh(positions=g.vertices, faces=g.faces, normals=normals, uvs=uvs, material=0, name=str(name))
        instances.append(Instance(mesh, np.asarray(world, float), (-1, -1)))
    if not instances:
        raise NormalkitError(f"{path}: holds no triangles")
    return Scene(instances=instances, materials=[Material(name="default")], path=str(path))


LOADERS: dict[str, Callable[[Path], Scene]] = {
    ".gltf": read_gltf, ".glb": read_gltf, ".obj": _read_trimesh, ".ply": _read_trimesh,
}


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
