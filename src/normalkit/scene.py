"""Scenes: meshes placed by world matrices, with materials and images (plain data, no GL, no files)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .mesh import Mesh


@dataclass
class TextureRef:
    """A material's use of an image: which image, which UV set, and glTF's extras on top."""

    image: int  #: index into Scene.images
    texcoord: int = 0  #: which UV set (TEXCOORD_0 or TEXCOORD_1)
    #: the slot's factor: normalTexture.scale (multiplies the map's x and y) or occlusionTexture.strength
    scale: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)  #: KHR_texture_transform
    rotation: float = 0.0
    uv_scale: tuple[float, float] = (1.0, 1.0)
    #: the glTF slot it was read from ("normalTexture", "occlusionTexture", ...; io/gltf/constants.SLOTS), which
    #: says what ``scale`` means; "" for a reference made in Python (the Material's field says the slot)
    slot: str = ""

    def uv_matrix(self) -> NDArray:
        """3x3 matrix taking (u, v, 1) to the transformed UV (KHR_texture_transform: T * R * S)."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        t = np.array([[1, 0, self.offset[0]], [0, 1, self.offset[1]], [0, 0, 1]])
        r = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        sc = np.diag([self.uv_scale[0], self.uv_scale[1], 1.0])
        return t @ r @ sc


ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")


@dataclass
class Material:
    """glTF 2.0's metallic-roughness material, read by both lighting paths (docs/rendering.md).

    The Blinn-Phong path uses base colour, normal map, occlusion (on its ambient term), emission and alpha;
    the PBR path uses everything. Defaults are the lecture scenes' (a dielectric of middling roughness);
    the glTF reader fills in glTF's own defaults (metallic 1, roughness 1) where a file says nothing.
    """

    name: str = ""
    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  #: linear RGBA factor
    base_color_texture: TextureRef | None = None  #: sRGB, alpha in A
    normal_texture: TextureRef | None = None
    metallic: float = 0.0
    roughness: float = 0.5
    metallic_roughness_texture: TextureRef | None = None  #: linear: roughness in G, metalness in B
    occlusion_texture: TextureRef | None = None  #: linear, R; ``scale`` is the strength
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: linear factor
    emissive_texture: TextureRef | None = None  #: sRGB
    emissive_strength: float = 1.0  #: KHR_materials_emissive_strength
    alpha_mode: str = "OPAQUE"  #: OPAQUE, MASK (alpha_cutoff) or BLEND
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    unsupported: tuple[str, ...] = ()  #: the material's glTF extensions that are not drawn (named in notes)


LIGHT_KINDS = ("directional", "point", "spot")


@dataclass
class Light:
    """A punctual light (KHR_lights_punctual's three kinds), in world space.

    directional: ``vector`` points *toward* the light; point and spot: ``vector`` is the position, and a
    spot shines along ``direction``. Units follow KHR_lights_punctual in the PBR path: ``intensity`` is
    lux for a directional light and candela for point and spot lights (inverse-square falloff, windowed
    to zero at ``range`` when one is given). The Blinn-Phong path multiplies its terms by it.
    """

    kind: str = "directional"
    vector: tuple[float, float, float] = (-0.5, 0.6, 0.8)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)  #: linear
    intensity: float = 1.0
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)  #: spot only: where it shines
    range: float | None = None  #: point and spot: distance where the light reaches zero (None: no limit)
    inner_cone: float = 0.0  #: spot: radians from the axis where the falloff starts
    outer_cone: float = 0.7853981633974483  #: spot: radians from the axis where it reaches zero (pi / 4)
    name: str = ""

    def __post_init__(self) -> None:
        from .errors import NormalkitError

        if self.kind not in LIGHT_KINDS:
            raise NormalkitError(f"light: kind must be one of {', '.join(LIGHT_KINDS)}, got {self.kind!r}")
        values = [*self.vector, *self.color, self.intensity, *self.direction, self.inner_cone, self.outer_cone]
        if not all(np.isfinite(values)):
            raise NormalkitError(f"light {self.name!r}: holds a NaN or infinite value")
        if self.range is not None and not self.range > 0:
            raise NormalkitError(f"light {self.name!r}: range must be > 0, got {self.range}")


@dataclass
class ImageData:
    """An image of a scene: encoded bytes as stored in an asset, or pixels made in memory (or both).

    ``pixels`` is (H, W, C) uint8/uint16, or float32 in [0, 1] (a normal map's texels (n + 1) / 2).
    """

    data: bytes
    mime_type: str
    name: str = ""
    pixels: Any = None


@dataclass
class Instance:
    """One mesh placed in the world."""

    mesh: Mesh
    world: NDArray  #: (4, 4) float64, column vectors: p_world = world @ (p, 1)
    source: tuple[int, int] = (-1, -1)  #: (glTF mesh, primitive) it came from, or (-1, -1)
    name: str = ""  #: the node's name (what an artist named the object), or ""


@dataclass
class Scene:
    instances: list[Instance] = field(default_factory=list)
    materials: list[Material] = field(default_factory=list)
    images: list[ImageData] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)  #: the file's punctual lights, placed in the world
    document: Any = None  #: the pygltflib.GLTF2 this came from, kept so a rewrite keeps everything else
    path: str = ""
    #: the lighting its materials were made for, what ``render`` uses unless told: "pbr" where the file's
    #: materials are metallic-roughness (glTF; USD's UsdPreviewSurface; FBX through ufbx's PBR reading of
    #: Blender's, Maya's and Max's materials), "phong" for the lecture's scenes and files without materials
    shading: str = "phong"

    def unique_meshes(self) -> dict[tuple[int, int], Mesh]:
        """Each source primitive once (several nodes may place the same one)."""
        out: dict[tuple[int, int], Mesh] = {}
        for inst in self.instances:
            out.setdefault(inst.source, inst.mesh)
        return out

    def bounds(self) -> NDArray:
        """(2, 3) world-space bounding box of all instances."""
        corners = []
        for inst in self.instances:
            if len(inst.mesh.positions) == 0:
                continue
            lo, hi = inst.mesh.bounds()
            box = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            corners.append(box @ inst.world[:3, :3].T + inst.world[:3, 3])
        if not corners:
            return np.zeros((2, 3))
        allc = np.concatenate(corners)
        return np.stack([allc.min(0), allc.max(0)])
