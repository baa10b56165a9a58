"""The OpenGL renderer: one moderngl context, scenes in, pixels or AOVs out.

The pipeline is the lecture's: a vertex buffer with position, normal, UV and tangent (vec4); the
vertex stage moves normals by the world inverse-transpose and tangents by the world matrix; the
pixel stage unpacks the map, rebuilds the frame and lights with the same equations as without a map
(``shaders/*.glsl``). A context belongs to the thread that made it: see :mod:`.worker` for servers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from ..frame import FRAMES
from ..mesh import Mesh
from ..scene import ImageData, Material, Scene
from .camera import Camera, frame_bounds
from .programs import ProgramCache

SHADINGS = ("normal-mapped", "flat", "vertex", "world-space")
AOVS = ("normal", "tangent", "bitangent", "uv", "normal-map", "interp-normal", "interp-tangent")
_GL_SRGB8_ALPHA8 = 0x8C43


@dataclass
class Light:
    """A directional light (``vector`` points toward the light) or a point light (``vector`` is its position)."""

    kind: str = "directional"
    vector: tuple[float, float, float] = (-0.5, 0.6, 0.8)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("directional", "point"):
            raise NormalkitError(f"light: kind must be 'directional' or 'point', got {self.kind!r}")


@dataclass
class RenderSettings:
    size: tuple[int, int] = (960, 540)  #: (width, height) in pixels
    camera: Camera | None = None  #: None frames the scene's bounds
    lights: list[Light] = field(default_factory=lambda: [Light()])
    ambient: float = 0.05
    specular: float = 0.25
    shininess: float = 48.0
    shading: str = "normal-mapped"
    frame: str = "mikktspace"
    aov: str | None = None  #: None renders colour; else one of AOVS (float32, 1 sample)
    samples: int = 4  #: MSAA samples for colour
    normal_map_y: str = "opengl"  #: the maps' green convention ('directx' flips Y)
    ignore_handedness: bool = False  #: teaching switch: treat every w as +1
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: sRGB
    anisotropy: float = 1.0  #: texture anisotropy; cheap on GPUs, ~0.5 s a 1080p frame on llvmpipe at 8

    def validate(self) -> None:
        w, h = self.size
        if not (1 <= w <= 16384 and 1 <= h <= 16384):
            raise NormalkitError(f"size: expected width and height in 1..16384, got {w}x{h}")
        if self.shading not in SHADINGS:
            raise NormalkitError(f"shading: expected one of {', '.join(SHADINGS)}, got {self.shading!r}")
        if self.frame not in FRAMES:
            raise NormalkitError(f"frame: expected one of {', '.join(FRAMES)}, got {self.frame!r}")
        if self.aov is not None and self.aov not in AOVS:
            raise NormalkitError(f"aov: expected one of {', '.join(AOVS)}, got {self.aov!r}")
        if len(self.lights) > 8:
            raise NormalkitError(f"lights: at most 8, got {len(self.lights)}")
        if self.samples < 1:
            raise NormalkitError(f"samples: expected >= 1, got {self.samples}")


@dataclass
class RenderResult:
    pixels: NDArray  #: (H, W, 4) uint8 sRGB colour, or float32 AOV; row 0 at the top
    mask: NDArray  #: (H, W) bool: where something was drawn


def create_context(*, standalone: bool = True):
    """A headless OpenGL 3.3+ context through EGL (Mesa llvmpipe on CPUs, the GPU's driver elsewhere),
    or, with ``standalone=False``, the context current in this thread (a window's)."""
    import moderngl

    if not standalone:
        return moderngl.create_context(require=330)
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]
    except Exception as exc:
        raise NormalkitError(f"OpenGL: could not create a headless EGL context ({exc}); install libegl1 and "
                             "libgl1-mesa-dri (Mesa) or a GPU driver") from None


class Renderer:
    """Draws :class:`~normalkit.scene.Scene` objects. Pass ``ctx`` to draw inside an existing context."""

    def __init__(self, ctx=None):
        self.ctx = ctx if ctx is not None else create_context()
        self.programs = ProgramCache(self.ctx)
        # GPU resources of the scene drawn last. The entries hold the Python objects themselves: keyed by
        # id() alone, a new object could reuse a collected one's id and be drawn with its stale buffers.
        self._scene: Scene | None = None
        self._buffers: dict[int, Any] = {}  # id(mesh) -> (mesh, vertex buffer, index buffer): one upload per mesh
        self._vaos: dict[tuple[int, int], Any] = {}  # (id(mesh), id(program)) -> vertex array over those buffers
        self._textures: dict[tuple[int, str], Any] = {}  # (id(image), kind) -> (image, texture)

    @property
    def info(self) -> str:
        return f"{self.ctx.info['GL_RENDERER']} / OpenGL {self.ctx.info['GL_VERSION']}"

    # ------------------------------------------------------------ resources
    def _forget(self, scene: Scene | None) -> None:
        """Release the cached GPU resources unless ``scene`` is the very scene they belong to."""
        if scene is not None and scene is self._scene:
            return
        for vao in self._vaos.values():
            vao.release()
        for _, vbo, ibo in self._buffers.values():
            vbo.release()
            ibo.release()
        for _, tex in self._textures.values():
            tex.release()
        self._buffers, self._vaos, self._textures, self._scene = {}, {}, {}, scene

    def _mesh_arrays(self, mesh: Mesh, program):
        """The mesh's vertex array for ``program``; its buffers are uploaded once, whatever the program."""
        entry = self._buffers.get(id(mesh))
        if entry is not None and entry[0] is not mesh:  # an id reused by a new object: drop the stale upload
            for key in [k for k in self._vaos if k[0] == id(mesh)]:
                self._vaos.pop(key).release()
            entry[1].release()
            entry[2].release()
            entry = None
        if entry is None:
            if mesh.normals is None:
                raise NormalkitError(f"mesh {mesh.name!r}: the renderer needs normals")
            n = len(mesh.positions)
            uv = mesh.uvs[0] if mesh.uvs else np.zeros((n, 2), np.float32)
            no_tangents = np.tile(np.array([1, 0, 0, 1], np.float32), (n, 1))
            tangent = mesh.tangents if mesh.tangents is not None else no_tangents
            data = np.concatenate([mesh.positions, mesh.normals, uv, tangent], axis=1).astype("f4")
            entry = (mesh, self.ctx.buffer(data.tobytes()), self.ctx.buffer(mesh.faces.astype("u4").tobytes()))
            self._buffers[id(mesh)] = entry
        key = (id(mesh), id(program))  # programs live in the ProgramCache for the context's life
        if key not in self._vaos:
            names = ("a_position", "a_normal", "a_uv", "a_tangent")
            present = [name for name in names if name in program]
            fmt = " ".join(f if name in present else f"{f[0]}x4"  # skip attributes the program does not read
                           for name, f in zip(names, ("3f", "3f", "2f", "4f"), strict=True))
            self._vaos[key] = self.ctx.vertex_array(program, [(entry[1], fmt, *present)], index_buffer=entry[2],
                                                    index_element_size=4)
        return self._vaos[key]

    def _texture(self, scene: Scene, index: int, kind: str):
        im: ImageData = scene.images[index]
        key = (id(im), kind)
        if key in self._textures and self._textures[key][0] is not im:  # an id reused by a new image
            self._textures.pop(key)[1].release()
        if key not in self._textures:
            if im.pixels is not None:
                a = np.asarray(im.pixels)
            else:
                from ..io import decode_image_bytes

                a = decode_image_bytes(im.data, what=f"image {index} ({im.name or im.mime_type})")
            self._textures[key] = (im, self._upload(a, srgb=(kind == "base")))
        return self._textures[key][1]

    def _upload(self, a: NDArray, *, srgb: bool):
        """A mipmapped RGBA texture. Colour is 8-bit sRGB (the GPU linearises when sampling); data (normal
        maps) keeps its own depth: UNORM8 / UNORM16 sample exactly c / max, float is uploaded as is."""
        import moderngl

        a = np.asarray(a)
        if a.ndim == 2:
            a = a[..., None]
        h, w, c = a.shape
        if srgb:
            src = a if a.dtype == np.uint8 else np.round(
                np.clip(a / (65535.0 if a.dtype == np.uint16 else 1.0), 0, 1) * 255).astype(np.uint8)
            rgba = np.empty((h, w, 4), np.uint8)
            rgba[..., :3] = src[..., :3] if c >= 3 else src[..., :1]
            rgba[..., 3] = src[..., 3] if c == 4 else 255
            tex = self.ctx.texture((w, h), 4, rgba.tobytes(), internal_format=_GL_SRGB8_ALPHA8)
        else:
            dtype, top = {np.dtype(np.uint8): ("f1", 255), np.dtype(np.uint16): ("nu2", 65535)}.get(
                a.dtype, ("f4", 1.0))
            store = np.uint8 if dtype == "f1" else np.uint16 if dtype == "nu2" else np.float32
            rgba = np.zeros((h, w, 4), store)
            rgba[..., : min(c, 3)] = a[..., : min(c, 3)]
            rgba[..., 3] = top
            if c == 2:  # two-channel map: rebuild z
                xy = rgba[..., :2].astype(np.float64) / top * 2 - 1
                z = (np.sqrt(np.clip(1 - (xy**2).sum(-1), 0, 1)) + 1) / 2 * top
                rgba[..., 2] = np.round(z) if store != np.float32 else z
            tex = self.ctx.texture((w, h), 4, rgba.tobytes(), dtype=dtype)
        tex.repeat_x = tex.repeat_y = True
        tex.build_mipmaps()
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        return tex

    # ------------------------------------------------------------ drawing
    def render(self, scene: Scene, settings: RenderSettings | None = None) -> RenderResult:
        import moderngl

        s = settings or RenderSettings()
        s.validate()
        if not scene.instances:
            raise NormalkitError("scene: nothing to draw")
        self._forget(scene)
        w, h = s.size
        camera = s.camera or frame_bounds(*scene.bounds(), azimuth=0.0, elevation=15.0)
        view, proj = camera.matrices(w / h)
        aov = s.aov is not None
        samples = 1 if aov else min(s.samples, self.ctx.max_samples or 1)
        if aov:
            color = self.ctx.texture((w, h), 4, dtype="f4")
            depth = self.ctx.depth_renderbuffer((w, h))
            fbo = self.ctx.framebuffer([color], depth)
        else:
            color = self.ctx.renderbuffer((w, h), 4, samples=samples)
            depth = self.ctx.depth_renderbuffer((w, h), samples=samples)
            fbo = self.ctx.framebuffer([color], depth)
        try:
            fbo.use()
            bg = (0.0, 0.0, 0.0, 0.0) if aov else (*s.background, 0.0)
            fbo.clear(*bg, depth=1.0)
            self.ctx.enable(moderngl.DEPTH_TEST)
            for inst in scene.instances:
                self._draw(scene, inst, s, view, proj, camera)
            self.ctx.disable(moderngl.CULL_FACE)
            if aov:
                raw = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)[::-1].copy()
                return RenderResult(raw, raw[..., 3] != 0)
            resolved = self.ctx.framebuffer([self.ctx.renderbuffer((w, h), 4)])
            try:
                self.ctx.copy_framebuffer(resolved, fbo)
                raw8 = np.frombuffer(resolved.read(components=4), np.uint8).reshape(h, w, 4)[::-1].copy()
            finally:
                for att in resolved.color_attachments:
                    att.release()
                resolved.release()
            return RenderResult(raw8, raw8[..., 3] > 0)
        finally:
            fbo.release()
            color.release()
            depth.release()

    def _draw(self, scene: Scene, inst, s: RenderSettings, view: NDArray, proj: NDArray, camera: Camera) -> None:
        import moderngl

        mesh = inst.mesh
        mat = scene.materials[mesh.material] if mesh.material is not None and mesh.material < len(scene.materials) \
            else Material()
        defines = []
        has_map = mat.normal_texture is not None and (s.shading in ("normal-mapped", "world-space")
                                                      or s.aov == "normal-map")
        if has_map:
            defines.append("HAS_NORMAL_MAP")
        if mat.base_color_texture is not None and s.aov is None:
            defines.append("HAS_BASE_COLOR_MAP")
        if s.frame == "orthonormal":
            defines.append("FRAME_ORTHONORMAL")
        if mat.double_sided:
            defines.append("DOUBLE_SIDED")
        if s.shading != "normal-mapped":
            defines.append("SHADING_" + s.shading.upper().replace("-", "_"))
        if s.aov is not None:
            defines.append("AOV_" + s.aov.upper().replace("-", "_"))
        prog = self.programs.get("mesh.vert", "mesh.frag", tuple(defines))
        world = np.asarray(inst.world, float)
        m3 = world[:3, :3]
        det = float(np.linalg.det(m3))
        if abs(det) < 1e-30:
            return  # a node scaled to nothing draws nothing
        uniforms = {
            "u_world": world, "u_world_inverse_transpose": np.linalg.inv(m3).T, "u_view_projection": proj @ view,
            "u_det_sign": 1.0 if det > 0 else -1.0, "u_eye": np.asarray(camera.eye, float),
            "u_base_color": np.asarray(mat.base_color, float), "u_normal_y_sign": -1.0 if s.normal_map_y == "directx"
            else 1.0, "u_handedness_use": 0.0 if s.ignore_handedness else 1.0,
            "u_ambient": np.full(3, s.ambient), "u_specular": s.specular, "u_shininess": s.shininess,
            "u_light_count": len(s.lights),
        }
        if has_map:
            assert mat.normal_texture is not None
            tex = self._texture(scene, mat.normal_texture.image, "normal")
            tex.anisotropy = s.anisotropy
            tex.use(location=0)
            uniforms.update(u_normal_map=0, u_normal_scale=mat.normal_texture.scale,
                            u_normal_uv=mat.normal_texture.uv_matrix())
        if "HAS_BASE_COLOR_MAP" in defines:
            assert mat.base_color_texture is not None
            tex = self._texture(scene, mat.base_color_texture.image, "base")
            tex.anisotropy = s.anisotropy
            tex.use(location=1)
            uniforms.update(u_base_color_map=1, u_base_color_uv=mat.base_color_texture.uv_matrix())
        pos = np.zeros((8, 4))
        col = np.zeros((8, 3))
        for i, light in enumerate(s.lights):
            pos[i, :3] = light.vector
            pos[i, 3] = 1.0 if light.kind == "point" else 0.0
            col[i] = np.asarray(light.color, float) * light.intensity
        uniforms.update(u_light_position=pos, u_light_color=col)
        for name, value in uniforms.items():
            if name not in prog:
                continue
            a = np.asarray(value)
            if isinstance(value, int | np.integer) or name in ("u_normal_map", "u_base_color_map", "u_light_count"):
                prog[name].value = int(value)
            elif a.ndim == 2 and a.shape[0] == a.shape[1]:
                prog[name].write(a.T.astype("f4").tobytes())  # GLSL matrices are column-major
            else:
                prog[name].write(a.astype("f4").tobytes())
        if mat.double_sided:
            self.ctx.disable(moderngl.CULL_FACE)
        else:
            self.ctx.enable(moderngl.CULL_FACE)
            self.ctx.front_face = "ccw" if det > 0 else "cw"  # a mirroring world matrix turns the winding
        self._mesh_arrays(mesh, prog).render(moderngl.TRIANGLES)

    def release(self) -> None:
        self._forget(None)
        self.ctx.release()
