"""What one draw call of the renderer is, as pure functions of the scene and the settings: the shader's features
(its ``#define``s), the textures it binds and where, and every uniform's value. No GL here, so all of it is
testable without a context; :meth:`Renderer._draw` only uploads what these return and draws.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from ..mesh import Mesh
from ..scene import ALPHA_MODES, Light, Material, Scene, TextureRef

if TYPE_CHECKING:
    from .camera import Camera
    from .renderer import RenderSettings

LIGHT_AOVS = ("diffuse", "specular")  #: AOVs that are lit (linear radiance of one lobe); the others are geometry
#: texture units: one per sampler of mesh.frag
SAMPLERS = {"u_normal_map": 0, "u_base_color_map": 1, "u_metallic_roughness_map": 2, "u_occlusion_map": 3,
            "u_emissive_map": 4, "u_env_specular": 5, "u_brdf_lut": 6}


@dataclass(frozen=True)
class Binding:
    """A material texture bound for a draw: the sampler's uniform prefix, the reference, how its texels are read
    ("normal", "base" (sRGB colour), "emissive" (sRGB), "data" (linear)) and its texture unit."""

    prefix: str
    ref: TextureRef
    kind: str
    unit: int


@dataclass(frozen=True)
class Features:
    defines: tuple[str, ...]
    bindings: tuple[Binding, ...] = field(default=())
    environment: bool = False  #: the image-based light is bound
    brdf_lut: bool = False  #: the split-sum table is bound (image-based light, energy compensation)


def material_of(scene: Scene, mesh: Mesh) -> Material:
    """The mesh's material, or the default one (glTF's: white, metallic 1, roughness 1) when it has none."""
    if mesh.material is not None and 0 <= mesh.material < len(scene.materials):
        return scene.materials[mesh.material]
    return Material()


def draw_order(scene: Scene, view: NDArray, s: RenderSettings) -> list[tuple[Any, bool]]:
    """Opaque and masked instances first, then blended ones from far to near (by their boxes' centres)."""
    solid: list[tuple[Any, bool]] = []
    blended: list[tuple[float, int, Any]] = []
    for inst in scene.instances:
        mat = material_of(scene, inst.mesh)
        if mat.alpha_mode == "BLEND" and s.aov is None:
            lo, hi = inst.mesh.bounds()
            centre = inst.world @ np.array([*((lo + hi) / 2), 1.0])
            blended.append(((view @ centre)[2], len(blended), inst))  # camera looks down -Z: far is low
        else:
            solid.append((inst, False))
    return solid + [(inst, True) for _, _, inst in sorted(blended, key=lambda t: (t[0], t[1]))]


def features(mat: Material, mesh: Mesh, s: RenderSettings, *, environment: bool, blend: bool) -> Features:
    """The shader variant and the textures of one draw: what the material has, what the settings ask for."""
    if mat.alpha_mode not in ALPHA_MODES:
        raise NormalkitError(f"material {mat.name!r}: alpha mode {mat.alpha_mode!r} is not one of "
                             f"{', '.join(ALPHA_MODES)}")
    colour = s.aov is None or s.aov in LIGHT_AOVS
    bindings: list[Binding] = []
    defines = []

    def bind(prefix: str, ref: TextureRef, kind: str, define: str) -> None:
        defines.append(define)
        bindings.append(Binding(prefix, ref, kind, SAMPLERS[prefix + "_map"]))

    if mat.normal_texture is not None and (s.normals in ("normal-mapped", "world-space") or s.aov == "normal-map"):
        bind("u_normal", mat.normal_texture, "normal", "HAS_NORMAL_MAP")
    if colour or mat.alpha_mode == "MASK":
        for prefix, ref, kind, define in (
                ("u_base_color", mat.base_color_texture, "base", "HAS_BASE_COLOR_MAP"),
                ("u_metallic_roughness", mat.metallic_roughness_texture, "data", "HAS_METALLIC_ROUGHNESS_MAP"),
                ("u_occlusion", mat.occlusion_texture, "data", "HAS_OCCLUSION_MAP"),
                ("u_emissive", mat.emissive_texture, "emissive", "HAS_EMISSIVE_MAP")):
            if ref is None or (kind != "base" and not colour):
                continue
            if prefix == "u_metallic_roughness" and s.shading != "pbr":
                continue
            bind(prefix, ref, kind, define)
        if mesh.colors is not None:
            defines.append("HAS_VERTEX_COLOR")
    if len(mesh.uvs) > 1 and any(b.ref.texcoord == 1 for b in bindings):
        defines.append("HAS_UV1")  # TEXCOORD_1 is interpolated only where a texture reads it
    if bindings and len({shared_uv(b.ref, mesh) for b in bindings}) == 1:
        defines.append("SHARED_UV")  # one set and transform for every texture: applied per vertex
    if mat.alpha_mode == "MASK":
        defines.append("ALPHA_MASK")
    if blend:
        defines.append("ALPHA_BLEND")
    if s.frame == "orthonormal":
        defines.append("FRAME_ORTHONORMAL")
    if mat.double_sided:
        defines.append("DOUBLE_SIDED")
    if s.normals != "normal-mapped":
        defines.append("NORMALS_" + s.normals.upper().replace("-", "_"))
    if s.aov is not None:
        defines.append("AOV_" + s.aov.upper().replace("-", "_"))
    lit_by_environment = False
    if colour and s.shading == "pbr":
        defines.append("LIGHTING_PBR")
        if environment:
            defines.append("HAS_ENVIRONMENT")
            lit_by_environment = True
        if s.energy_compensation:
            defines.append("ENERGY_COMPENSATION")
        if s.specular_aa:
            defines.append("SPECULAR_AA")
    if s.aov is None and s.output == "linear":
        defines.append("OUTPUT_LINEAR")
    elif s.tone() != "none":
        defines.append("TONEMAP_" + s.tone().upper())
    return Features(tuple(defines), tuple(bindings), lit_by_environment,
                    brdf_lut=lit_by_environment or "ENERGY_COMPENSATION" in defines)


def shared_uv(ref: TextureRef, mesh: Mesh) -> tuple:
    """What a texture's UV is made of on this mesh: its set and its transform (hashable)."""
    return (1 if ref.texcoord == 1 and len(mesh.uvs) > 1 else 0, tuple(np.asarray(ref.uv_matrix(), float).ravel()))


def world_determinant(world: NDArray) -> float:
    """The determinant of the world matrix's linear part: negative for a mirroring node, ~0 for one scaled to
    nothing (which draws nothing)."""
    return float(np.linalg.det(np.asarray(world, float)[:3, :3]))


def uniforms(inst: Any, mat: Material, f: Features, s: RenderSettings, view: NDArray, proj: NDArray,
             camera: Camera, lights: list[Light], environment: Any = None) -> dict[str, Any]:
    """Every uniform of one draw, by name (matrices as NumPy arrays, row-major: the upload transposes)."""
    world = np.asarray(inst.world, float)
    m3 = world[:3, :3]
    det = world_determinant(world)
    out: dict[str, Any] = {
        "u_world": world, "u_world_inverse_transpose": np.linalg.inv(m3).T, "u_view_projection": proj @ view,
        "u_det_sign": 1.0 if det > 0 else -1.0, "u_eye": np.asarray(camera.eye, float),
        "u_base_color": np.asarray(mat.base_color, float),
        "u_normal_y_sign": -1.0 if s.normal_map_y == "directx" else 1.0,
        "u_handedness_use": 0.0 if s.ignore_handedness else 1.0,
        "u_ambient": np.full(3, s.ambient), "u_specular": s.specular, "u_shininess": s.shininess,
        "u_metallic": float(mat.metallic), "u_roughness": float(mat.roughness),
        "u_emissive": np.asarray(mat.emissive, float) * mat.emissive_strength,
        "u_alpha_cutoff": float(mat.alpha_cutoff), "u_exposure": 2.0 ** s.exposure,
        "u_light_count": len(lights),
        "u_normal_scale": mat.normal_texture.scale if mat.normal_texture is not None else 1.0,
        "u_occlusion_strength": mat.occlusion_texture.scale if mat.occlusion_texture is not None else 1.0,
    }
    for b in f.bindings:
        out[b.prefix + "_map"] = b.unit
        out[b.prefix + "_uv"] = b.ref.uv_matrix()
        out[b.prefix + "_set"] = 1 if b.ref.texcoord == 1 and len(inst.mesh.uvs) > 1 else 0
    if "SPECULAR_AA" in f.defines:
        out["u_view_rotation"] = np.asarray(view, float)[:3, :3]
    if "SHARED_UV" in f.defines:
        out["u_shared_uv"] = f.bindings[0].ref.uv_matrix()
        out["u_shared_set"] = shared_uv(f.bindings[0].ref, inst.mesh)[0]
    if f.brdf_lut:
        out["u_brdf_lut"] = SAMPLERS["u_brdf_lut"]
    if f.environment:
        out.update(u_env_specular=SAMPLERS["u_env_specular"], u_env_sh=environment.sh,
                   u_env_max_lod=float(len(environment.levels) - 1), u_env_intensity=float(s.environment_intensity))
    out.update(light_uniforms(lights))
    return out


def light_uniforms(lights: list[Light]) -> dict[str, NDArray]:
    """The lights as lights.glsl reads them (8 slots)."""
    pos, direction, params, col = np.zeros((8, 4)), np.zeros((8, 3)), np.zeros((8, 4)), np.zeros((8, 3))
    for i, light in enumerate(lights):
        pos[i, :3] = light.vector
        pos[i, 3] = {"directional": 0.0, "point": 1.0, "spot": 2.0}[light.kind]
        d = np.asarray(light.direction, float)
        direction[i] = d / max(float(np.linalg.norm(d)), 1e-30)
        if light.range is not None:
            params[i, 0] = 1.0 / light.range
        if light.kind == "spot":  # KHR_lights_punctual: saturate(cd * scale + offset)^2
            cos_outer, cos_inner = np.cos(light.outer_cone), np.cos(light.inner_cone)
            scale = 1.0 / max(1e-3, cos_inner - cos_outer)
            params[i, 1], params[i, 2] = scale, -cos_outer * scale
        col[i] = np.asarray(light.color, float) * light.intensity
    return {"u_light_position": pos, "u_light_direction": direction, "u_light_params": params,
            "u_light_color": col}


def over_background(premultiplied: NDArray, background: Any) -> NDArray:
    """The frame as written: the renderer draws premultiplied over nothing (edges and BLEND surfaces hold colour
    x coverage); with no ``background`` the colour is un-premultiplied to the straight alpha PNG means, else it
    is composited over the colour (in the frame's own encoding, as the GPU blends) with alpha 1.
    uint8 (sRGB) or float32 (linear) RGBA; a new array. Compiled (native/kernels.cpp; its twin, the NumPy
    expression it replaced, is tests/twins/draw.py): 3.6 ms for a 1024² frame where NumPy took 79 ms."""
    from .._native import over_background as kernel

    a = np.ascontiguousarray(premultiplied)
    out = np.empty_like(a)
    kernel(a, np.asarray(() if background is None else background, np.float32).reshape(-1), out)
    return out
