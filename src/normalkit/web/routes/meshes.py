"""Meshes for the 3D view: the built-in ones and the user's model, with MikkTSpace tangents, as base64 arrays."""

from __future__ import annotations

import base64
import functools

import numpy as np
from fastapi import APIRouter, Request

from ...errors import NormalkitError
from .. import session as S
from ..studio import read_body

router = APIRouter()
MESHES = ("sphere", "cube", "cylinder", "torus", "plane")


def _mesh_payload(mesh) -> dict:
    def b64(a, dtype):
        return base64.b64encode(np.ascontiguousarray(a, dtype).tobytes()).decode()

    return {"name": mesh.name, "vertices": len(mesh.positions), "triangles": len(mesh.faces),
            "position": b64(mesh.positions, "<f4"), "normal": b64(mesh.normals, "<f4"),
            "uv": b64(mesh.uvs[0], "<f4"), "tangent": b64(mesh.tangents, "<f4"),
            "index": b64(mesh.faces.reshape(-1), "<u4")}


@functools.lru_cache(maxsize=8)
def builtin_mesh(name: str):
    from ...mesh import cube, plane, torus, uv_sphere
    from ...tangents import compute_tangents

    if name not in MESHES:
        raise NormalkitError(f"mesh: expected one of {', '.join(MESHES)}, got {name[:20]!r}")
    make = {"sphere": lambda: uv_sphere(128, 256),  # 65,024 triangles
            "cube": lambda: cube(1.6), "torus": lambda: torus(0.9, 0.38, rings=192, sides=96),
            "plane": lambda: plane(2.0, 2.0, segments=(128, 128)), "cylinder": _cylinder}[name]  # tessellated:
    # the displacement preview moves vertices
    mesh, _ = compute_tangents(make())
    return mesh.with_(name=name)


def _cylinder():
    from ...mesh import Mesh

    rows, cols = 2, 96
    a = np.linspace(0, 2 * np.pi, cols + 1)
    y = np.linspace(-0.9, 0.9, rows)
    pos = np.array([(np.sin(t) * 0.8, yy, np.cos(t) * 0.8) for yy in y[::-1] for t in a], np.float32)
    nrm = np.array([(np.sin(t), 0.0, np.cos(t)) for _ in y for t in a], np.float32)
    uv = np.array([(i / cols, r / (rows - 1)) for r in range(rows) for i in range(cols + 1)], np.float32)
    faces = []
    for i in range(cols):
        a0, b0 = i, i + cols + 1
        faces += [(a0, b0, a0 + 1), (a0 + 1, b0, b0 + 1)]
    return Mesh(positions=pos, faces=np.array(faces), normals=nrm, uvs=[uv * (3.0, 1.0)], name="cylinder")


@router.get("/api/mesh/{name}")
def mesh(name: str):
    """A built-in mesh with MikkTSpace tangents, as base64 little-endian arrays."""
    return _mesh_payload(builtin_mesh(name))


@router.post("/api/mesh")
async def user_mesh(request: Request, name: str = "model.glb"):
    """The user's model (glTF/GLB/OBJ/PLY/FBX/USD), all primitives merged in world space, tangents as
    ``normalkit tangents``, with its parts and materials (normalkit.web.model)."""
    import tempfile
    from pathlib import Path

    from ..model import model_payload

    data = await read_body(request)
    safe = S.safe_name(name)
    with tempfile.TemporaryDirectory(prefix="normalkit-mesh-") as tmp:
        path = Path(tmp) / safe
        path.write_bytes(data)
        try:
            return model_payload(path, safe)
        except NormalkitError as exc:
            raise NormalkitError(str(exc).replace(str(path), safe)) from None


def view_payload(m, name: str) -> dict:
    """A model as the 3D view takes it: normals and tangents (the file's, or computed as ``normalkit tangents``
    and the bake compute them), centred and scaled to radius 1."""
    from ...mesh import vertex_normals
    from ...tangents import compute_tangents

    if not m.uvs:
        raise NormalkitError(f"{name}: has no texture coordinates, so a normal map cannot be placed on it")
    if m.normals is None:
        m = m.with_(normals=vertex_normals(m.positions, m.faces))
    tangents = "file"
    if m.tangents is None:
        m, _ = compute_tangents(m)
        tangents = "mikktspace"
    lo, hi = m.positions.min(axis=0), m.positions.max(axis=0)  # fit the view: centred, within radius 1
    centred = m.positions - (lo + hi) / 2
    scale = 1.0 / max(float(np.sqrt((centred * centred).sum(axis=1).max())), 1e-12)
    return {**_mesh_payload(m.with_(positions=centred * scale, name=name)), "tangents": tangents}


@router.get("/api/bake/mesh")
def bake_mesh(request: Request):
    """The bake's low-poly (``normalkit studio --bake``), as the 3D view takes it."""
    return _bake(request).mesh


@router.get("/api/bake/map.png")
def bake_map(request: Request, map: str = "normal"):  # noqa: A002 - the query's name
    """One of the bake's maps as an 8-bit PNG to look at."""
    from fastapi import Response

    return Response(_bake(request).png(map), media_type="image/png")


def _bake(request: Request):
    view = request.app.state.studio.session.bake
    if view is None:
        raise NormalkitError("bake: this studio shows no bake (start it with normalkit studio --bake REPORT.json)")
    return view
