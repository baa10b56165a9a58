"""The lecture's scenes as data: a sphere of rocks, a brick wall (mapped or real geometry), a cube.

No GL here: each function returns a :class:`~normalkit.scene.Scene` with tangents computed
(MikkTSpace) and procedural textures, and :data:`CAMERAS` holds the view each figure uses.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .catalog import BUILTIN_SCENES
from .generate import normals_from_height
from .mesh import Mesh, brick_wall_geometry, cube, plane, uv_sphere
from .scene import ImageData, Instance, Material, Scene, TextureRef
from .tangents import compute_tangents
from .textures import bricks, rocks

BUILTIN = BUILTIN_SCENES  # declared in normalkit.catalog, where importing is cheap


@lru_cache(maxsize=4)
def _maps(kind: str, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(albedo uint8 sRGB, normal map uint8 texels, as an asset ships them) of a procedural texture."""
    albedo, height = rocks(size) if kind == "rocks" else bricks(size)
    strength = size / 16 if kind == "rocks" else size / 64
    n = normals_from_height(height, strength=strength, kernel="sobel", edges="wrap", bits=8)
    return np.round(albedo * 255).astype(np.uint8), n


def _textured(mesh: Mesh, kind: str, *, size: int, uv_scale=(1.0, 1.0), normal_map: bool = True) -> Scene:
    albedo, normals = _maps(kind, size)
    images = [ImageData(b"", "image/png", f"{kind}_albedo", albedo)]
    mat = Material(name=kind, base_color_texture=TextureRef(0, uv_scale=uv_scale), roughness=0.6)
    if normal_map:
        images.append(ImageData(b"", "image/png", f"{kind}_normal", normals))
        mat.normal_texture = TextureRef(1, uv_scale=uv_scale)
    if mesh.tangents is None:
        mesh, _ = compute_tangents(mesh)
    return Scene(instances=[Instance(mesh.with_(material=0), np.eye(4))], materials=[mat], images=images)


def rocks_sphere(*, size: int = 512, normal_map: bool = True) -> Scene:
    """A UV sphere wrapped in a field of rounded rocks (4 tiles around, 2 from pole to pole)."""
    return _textured(uv_sphere(48, 96), "rocks", size=size, uv_scale=(4.0, 2.0), normal_map=normal_map)


def brick_wall(*, uv_scale: float = 1.0, size: int = 512, normal_map: bool = True) -> Scene:
    """Two triangles and a brick map; ``uv_scale`` 3 makes it three times longer with the same two."""
    return _textured(plane(2.0 * uv_scale, 2.0, uv_scale=(uv_scale, 1.0)), "bricks", size=size, normal_map=normal_map)


def brick_wall_real(*, repeat: int = 1, size: int = 512) -> Scene:
    """The same wall as real geometry: every brick a box (the bricks' colour only, no normal map)."""
    mesh = brick_wall_geometry(2.0, 2.0, repeat=repeat)
    return _textured(mesh, "bricks", size=size, normal_map=False)


def cube_scene(*, size: int = 512) -> Scene:
    """A cube with the same brick map on every face (the lecture's tangent-space example)."""
    return _textured(cube(2.0), "bricks", size=size)


def builtin(name: str, *, uv_scale: float = 1.0, size: int = 512) -> Scene:
    from .errors import NormalkitError

    if name == "rocks-sphere":
        return rocks_sphere(size=size)
    if name == "brick-wall":
        return brick_wall(uv_scale=uv_scale, size=size)
    if name == "brick-wall-geometry":
        return brick_wall_real(repeat=max(1, int(round(uv_scale))), size=size)
    if name == "cube":
        return cube_scene(size=size)
    raise NormalkitError(f"scene: unknown built-in {name!r}; expected a mesh file or one of {', '.join(BUILTIN)}")


#: (eye, target) per built-in scene
CAMERAS = {
    "rocks-sphere": ((0.0, 0.6, 3.4), (0.0, 0.0, 0.0)),
    "brick-wall": ((0.0, 0.0, 3.2), (0.0, 0.0, 0.0)),
    "brick-wall-geometry": ((0.0, 0.0, 3.2), (0.0, 0.0, 0.0)),
    "cube": ((3.0, 2.4, 3.6), (0.0, 0.0, 0.0)),
}
