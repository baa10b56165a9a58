"""The OpenGL renderer: one moderngl context, scenes in, pixels or AOVs out.

The pipeline is the lecture's: a vertex buffer with position, normal, UV and tangent (vec4); the
vertex stage moves normals by the world inverse-transpose and tangents by the world matrix; the
pixel stage unpacks the map, rebuilds the frame and lights with the same equations as without a map
(``shaders/*.glsl``). A context belongs to the thread that made it: see :mod:`.worker` for servers.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from ..frame import FRAMES
from ..mesh import Mesh
from ..scene import ImageData, Light, Scene
from .camera import Camera, frame_bounds
from .draw import (
    LIGHT_AOVS,
    SAMPLERS,
    draw_order,
    features,
    material_of,
    over_background,
    uniforms,
    world_determinant,
)
from .programs import ProgramCache

SHADINGS = ("phong", "pbr")  #: lighting models: the lecture's Blinn-Phong, glTF's metallic-roughness
NORMALS = ("normal-mapped", "flat", "vertex", "world-space")  #: where the shading normal comes from
AOVS = ("normal", "tangent", "bitangent", "uv", "normal-map", "interp-normal", "interp-tangent", *LIGHT_AOVS)
TONE_MAPPINGS = ("neutral", "aces", "none")
OUTPUTS = ("srgb8", "linear")
#: The PBR path's default key light, lux: with the studio environment a white Lambertian surface stays
#: below 1 after the neutral tone mapping (tested), as the lecture's default light does in its path.
PBR_KEY_LUX = 2.0
_GL_SRGB8_ALPHA8 = 0x8C43


def default_lights(shading: str) -> list[Light]:
    """The light a scene without its own gets: one from the upper left (lux in the PBR path)."""
    return [Light(intensity=PBR_KEY_LUX if shading == "pbr" else 1.0)]


@dataclass
class RenderSettings:
    size: tuple[int, int] = (960, 540)  #: (width, height) in pixels
    camera: Camera | None = None  #: None frames the scene's bounds
    lights: list[Light] | None = None  #: None: the scene's own (glTF's KHR_lights_punctual), else default_lights
    shading: str = "phong"  #: "phong" (the lecture's) or "pbr" (glTF metallic-roughness)
    normals: str = "normal-mapped"  #: or flat, vertex, world-space (the lecture's wrong way)
    ambient: float = 0.05  #: phong
    specular: float = 0.25  #: phong
    shininess: float = 48.0  #: phong
    environment: Any = "studio"  #: pbr: "studio", None, an (H, 2H, 3) radiance array or a Prefiltered
    environment_intensity: float = 1.0
    exposure: float = 0.0  #: EV: colour x 2^exposure before tone mapping
    tone_mapping: str | None = None  #: neutral, aces, none; None: neutral for pbr, none for phong
    output: str = "srgb8"  #: "linear": float32 radiance x 2^exposure, no tone mapping, no sRGB
    frame: str = "mikktspace"
    aov: str | None = None  #: None renders colour; else one of AOVS (float32, 1 sample)
    samples: int = 4  #: MSAA samples for colour
    normal_map_y: str = "opengl"  #: the maps' green convention ('directx' flips Y)
    ignore_handedness: bool = False  #: teaching switch: treat every w as +1
    #: None: transparent (colour written with straight alpha, as PNG means it); an sRGB colour: composited over it,
    #: alpha 1 (what the GPU does over an opaque clear, edges included)
    background: tuple[float, float, float] | None = None
    anisotropy: float = 1.0  #: texture anisotropy; cheap on GPUs, ~0.5 s a 1080p frame on llvmpipe at 8
    #: PBR: give back the energy single-scattering GGX loses (brdf.glsl's energy_compensation); off: glTF's model
    energy_compensation: bool = False
    #: PBR: three.js's geometric specular anti-aliasing (brdf.glsl's specular_aa); off: glTF's model
    specular_aa: bool = False

    def validate(self) -> None:
        w, h = self.size
        if not (1 <= w <= 16384 and 1 <= h <= 16384):
            raise NormalkitError(f"size: expected width and height in 1..16384, got {w}x{h}")
        if self.shading not in SHADINGS:
            hint = f" ({self.shading!r} is a normals choice now: normals={self.shading!r})" \
                if self.shading in NORMALS else ""
            raise NormalkitError(f"shading: expected one of {', '.join(SHADINGS)}, got {self.shading!r}{hint}")
        if self.normals not in NORMALS:
            raise NormalkitError(f"normals: expected one of {', '.join(NORMALS)}, got {self.normals!r}")
        if self.frame not in FRAMES:
            raise NormalkitError(f"frame: expected one of {', '.join(FRAMES)}, got {self.frame!r}")
        if self.aov is not None and self.aov not in AOVS:
            raise NormalkitError(f"aov: expected one of {', '.join(AOVS)}, got {self.aov!r}")
        if self.tone_mapping is not None and self.tone_mapping not in TONE_MAPPINGS:
            raise NormalkitError(f"tone_mapping: expected one of {', '.join(TONE_MAPPINGS)}, got "
                                 f"{self.tone_mapping!r}")
        if self.output not in OUTPUTS:
            raise NormalkitError(f"output: expected one of {', '.join(OUTPUTS)}, got {self.output!r}")
        if self.lights is not None and len(self.lights) > 8:
            raise NormalkitError(f"lights: at most 8, got {len(self.lights)}")
        if self.samples < 1:
            raise NormalkitError(f"samples: expected >= 1, got {self.samples}")
        if not (np.isfinite(self.exposure) and -30 <= self.exposure <= 30):
            raise NormalkitError(f"exposure: expected an EV in -30..30, got {self.exposure}")
        if not (np.isfinite(self.environment_intensity) and self.environment_intensity >= 0):
            raise NormalkitError(f"environment_intensity: expected a finite number >= 0, got "
                                 f"{self.environment_intensity}")

    def tone(self) -> str:
        return self.tone_mapping or ("neutral" if self.shading == "pbr" else "none")


@dataclass
class RenderResult:
    pixels: NDArray  #: (H, W, 4) uint8 sRGB colour, float32 linear colour (output="linear"), or float32 AOV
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
        self._targets: dict[tuple, Any] = {}  # (size, samples, dtype) -> framebuffers, kept between frames
        self._environments: dict[int, Any] = {}  # id(source) -> (source, Prefiltered, texture)
        self._lut = None
        #: seconds of the last frame's stages: "draw" (commands issued), "finish" (the GPU or llvmpipe
        #: completing them), "resolve" (the multisample resolve), "read" (the copy to NumPy)
        self.timings: dict[str, float] = {}

    @property
    def info(self) -> str:
        with self.ctx:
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
            uv1 = mesh.uvs[1] if len(mesh.uvs) > 1 else uv
            no_tangents = np.tile(np.array([1, 0, 0, 1], np.float32), (n, 1))
            tangent = mesh.tangents if mesh.tangents is not None else no_tangents
            color = mesh.colors if mesh.colors is not None else np.ones((n, 4), np.float32)
            data = np.concatenate([mesh.positions, mesh.normals, uv, tangent, uv1, color], axis=1).astype("f4")
            entry = (mesh, self.ctx.buffer(data.tobytes()), self.ctx.buffer(mesh.faces.astype("u4").tobytes()))
            self._buffers[id(mesh)] = entry
        key = (id(mesh), id(program))  # programs live in the ProgramCache for the context's life
        if key not in self._vaos:
            names = ("a_position", "a_normal", "a_uv", "a_tangent", "a_uv1", "a_color")
            present = [name for name in names if name in program]
            fmt = " ".join(f if name in present else f"{f[0]}x4"  # skip attributes the program does not read
                           for name, f in zip(names, ("3f", "3f", "2f", "4f", "2f", "4f"), strict=True))
            self._vaos[key] = self.ctx.vertex_array(program, [(entry[1], fmt, *present)], index_buffer=entry[2],
                                                    index_element_size=4)
        return self._vaos[key]

    def _texture(self, scene: Scene, index: int, kind: str):
        """Image ``index`` as a texture of ``kind``: base / emissive (sRGB colour), normal, data (linear)."""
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
            self._textures[key] = (im, self._upload(a, srgb=kind in ("base", "emissive"), normal=kind == "normal"))
        return self._textures[key][1]

    def _upload(self, a: NDArray, *, srgb: bool, normal: bool = False):
        """A mipmapped RGBA texture. Colour is 8-bit sRGB (the GPU linearises when sampling); data (normal
        maps, metallic-roughness, occlusion) keeps its own depth: UNORM8 / UNORM16 sample exactly c / max,
        float is uploaded as is. A two-channel normal map gets its z rebuilt."""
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
            rgba[..., 3] = src[..., 3] if c == 4 else src[..., 1] if c == 2 else 255  # grey + alpha keeps it
            tex = self.ctx.texture((w, h), 4, rgba.tobytes(), internal_format=_GL_SRGB8_ALPHA8)
        else:
            dtype, top = {np.dtype(np.uint8): ("f1", 255), np.dtype(np.uint16): ("nu2", 65535)}.get(
                a.dtype, ("f4", 1.0))
            store = np.uint8 if dtype == "f1" else np.uint16 if dtype == "nu2" else np.float32
            rgba = np.zeros((h, w, 4), store)
            if c == 1:  # grey data (occlusion): every channel
                rgba[..., :3] = a[..., :1]
            else:
                rgba[..., : min(c, 3)] = a[..., : min(c, 3)]
            rgba[..., 3] = top
            if c == 2 and normal:  # two-channel map: rebuild z
                xy = rgba[..., :2].astype(np.float64) / top * 2 - 1
                z = (np.sqrt(np.clip(1 - (xy**2).sum(-1), 0, 1)) + 1) / 2 * top
                rgba[..., 2] = np.round(z) if store != np.float32 else z
            tex = self.ctx.texture((w, h), 4, rgba.tobytes(), dtype=dtype)
        tex.repeat_x = tex.repeat_y = True
        tex.build_mipmaps()
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        return tex

    def _environment(self, source):
        """(Prefiltered, specular texture) of an environment setting, prepared once per source object."""
        import moderngl

        from ..environment import Prefiltered, prefilter

        if isinstance(source, str):
            if source != "studio":
                raise NormalkitError(f"environment: expected 'studio', None, an array or a Prefiltered, got "
                                     f"{source!r}")
            source = _studio()
        entry = self._environments.get(id(source))
        if entry is not None and entry[0] is source:
            return entry[1], entry[2]
        pre = source if isinstance(source, Prefiltered) else prefilter(np.asarray(source))
        h, w, _ = pre.levels[0].shape
        tex = self.ctx.texture((w, h), 4, half_float_texels(pre.levels[0], 4), dtype="f2")
        tex.build_mipmaps(0, len(pre.levels) - 1)
        for k, level in enumerate(pre.levels[1:], start=1):
            tex.write(half_float_texels(level, 4), level=k)
        tex.repeat_x, tex.repeat_y = True, False
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        for old in [k for k, e in self._environments.items() if e[0] is not source]:  # keep one
            self._environments.pop(old)[2].release()
        self._environments[id(source)] = (source, pre, tex)
        return pre, tex

    def _brdf_lut(self):
        import moderngl

        from ..pbr import brdf_lut

        if self._lut is None:
            lut = brdf_lut()
            self._lut = self.ctx.texture(lut.shape[1::-1], 2, np.ascontiguousarray(lut).tobytes(), dtype="f4")
            self._lut.repeat_x = self._lut.repeat_y = False
            self._lut.filter = (moderngl.LINEAR, moderngl.LINEAR)
        return self._lut

    def _target(self, w: int, h: int, samples: int, dtype: str):
        """Framebuffers for one frame size, kept for the next frame of that size: (draw fbo, resolve fbo)."""
        key = (w, h, samples, dtype)
        if key not in self._targets:
            self._drop_targets()
            if samples == 1:
                color = self.ctx.renderbuffer((w, h), 4, dtype=dtype)
                depth = self.ctx.depth_renderbuffer((w, h))
                self._targets[key] = (self.ctx.framebuffer([color], depth), None, (color, depth))
            else:
                color = self.ctx.renderbuffer((w, h), 4, samples=samples, dtype=dtype)
                depth = self.ctx.depth_renderbuffer((w, h), samples=samples)
                single = self.ctx.renderbuffer((w, h), 4, dtype=dtype)
                self._targets[key] = (self.ctx.framebuffer([color], depth), self.ctx.framebuffer([single]),
                                      (color, depth, single))
        return self._targets[key][:2]

    def _drop_targets(self) -> None:
        for fbo, resolved, parts in self._targets.values():
            for obj in (fbo, resolved, *parts):
                if obj is not None:
                    obj.release()
        self._targets.clear()

    # ------------------------------------------------------------ drawing
    def render(self, scene: Scene, settings: RenderSettings | None = None) -> RenderResult:
        with self.ctx:  # this renderer's context current (another Renderer in this thread may have taken over)
            return self._render(scene, settings)

    def _render(self, scene: Scene, settings: RenderSettings | None) -> RenderResult:
        import moderngl

        s = settings or RenderSettings()
        s.validate()
        if not scene.instances:
            raise NormalkitError("scene: nothing to draw")
        self._forget(scene)
        w, h = s.size
        camera = s.camera or frame_bounds(*scene.bounds(), azimuth=0.0, elevation=15.0)
        view, proj = camera.matrices(w / h)
        floats = s.aov is not None or s.output == "linear"
        samples = 1 if s.aov is not None else max(1, min(s.samples, self.ctx.max_samples or 1))
        fbo, resolved = self._target(w, h, samples, "f4" if floats else "f1")
        lights = s.lights if s.lights is not None else (scene.lights[:8] or default_lights(s.shading))
        env = None
        if s.shading == "pbr" and s.environment is not None and (s.aov is None or s.aov in LIGHT_AOVS):
            env = self._environment(s.environment)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)  # drawn premultiplied over nothing; the background comes after
        self.ctx.enable(moderngl.DEPTH_TEST)
        t0 = time.perf_counter()
        for inst, blend in draw_order(scene, view, s):
            if blend:
                self.ctx.enable(moderngl.BLEND)
                self.ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE,
                                       moderngl.ONE_MINUS_SRC_ALPHA)
                fbo.depth_mask = False
            self._draw(scene, inst, s, view, proj, camera, lights, env, blend)
        fbo.depth_mask = True
        self.ctx.disable(moderngl.BLEND)
        self.ctx.disable(moderngl.CULL_FACE)
        t1 = time.perf_counter()
        self.ctx.finish()
        t2 = time.perf_counter()
        source = fbo
        if resolved is not None:
            self.ctx.copy_framebuffer(resolved, fbo)
            self.ctx.finish()
            source = resolved
        t3 = time.perf_counter()
        if floats:
            raw = np.frombuffer(source.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)[::-1].copy()
            mask = raw[..., 3] != 0
            if s.aov is None:  # linear radiance: the background in linear too
                from ..shading import srgb_to_linear

                bg = None if s.background is None else srgb_to_linear(np.asarray(s.background, np.float32))
                raw = over_background(raw, bg)
            result = RenderResult(raw, mask)
        else:
            raw8 = np.frombuffer(source.read(components=4), np.uint8).reshape(h, w, 4)[::-1].copy()
            result = RenderResult(over_background(raw8, s.background), raw8[..., 3] > 0)
        self.timings = {"draw": t1 - t0, "finish": t2 - t1, "resolve": t3 - t2, "read": time.perf_counter() - t3}
        return result

    def _draw(self, scene: Scene, inst, s: RenderSettings, view: NDArray, proj: NDArray, camera: Camera,
              lights: list[Light], env, blend: bool) -> None:
        """One instance: the features, bindings and uniforms of render/draw.py, uploaded; then the draw call."""
        import moderngl

        det = world_determinant(inst.world)
        if abs(det) < 1e-30:
            return  # a node scaled to nothing draws nothing
        mat = material_of(scene, inst.mesh)
        f = features(mat, inst.mesh, s, environment=env is not None, blend=blend)
        prog = self.programs.get("mesh.vert", "mesh.frag", f.defines)
        for b in f.bindings:
            tex = self._texture(scene, b.ref.image, b.kind)
            tex.anisotropy = s.anisotropy
            tex.use(location=b.unit)
        if f.environment:
            pre, env_tex = env
            env_tex.use(location=SAMPLERS["u_env_specular"])
        if f.brdf_lut:
            self._brdf_lut().use(location=SAMPLERS["u_brdf_lut"])
        for name, value in uniforms(inst, mat, f, s, view, proj, camera, lights,
                                    env[0] if f.environment else None).items():
            if name not in prog:
                continue
            a = np.asarray(value)
            if isinstance(value, int | np.integer) or name == "u_light_count":
                prog[name].value = int(value)
            elif a.ndim == 2 and a.shape[0] == a.shape[1] and a.shape[0] in (3, 4):
                prog[name].write(a.T.astype("f4").tobytes())  # GLSL matrices are column-major
            else:
                prog[name].write(a.astype("f4").tobytes())
        # a mirroring world matrix turns the winding: the front face follows it, for culling and for
        # gl_FrontFacing (a double-sided surface's back side is told by it)
        self.ctx.front_face = "ccw" if det > 0 else "cw"
        if mat.double_sided:
            self.ctx.disable(moderngl.CULL_FACE)
        else:
            self.ctx.enable(moderngl.CULL_FACE)
        self._mesh_arrays(inst.mesh, prog).render(moderngl.TRIANGLES)

    def release(self) -> None:
        self._forget(None)
        self._drop_targets()
        for _, _, tex in self._environments.values():
            tex.release()
        self._environments.clear()
        if self._lut is not None:
            self._lut.release()
        self.ctx.release()


@functools.cache
def _studio():
    """The built-in studio environment, prefiltered once per process."""
    from ..environment import prefilter, studio_environment

    return prefilter(studio_environment(), name="studio")


def half_float_texels(a: NDArray, channels: int) -> bytes:
    """(H, W, C) floats as half-float texels of ``channels`` (missing ones 1): how the environment and, in the
    studio, the split-sum table are uploaded (half floats sample faster than RGB32F on llvmpipe, and WebGL2
    filters them without an extension)."""
    out = np.ones((*a.shape[:2], channels), np.float16)
    out[..., : a.shape[2]] = np.minimum(a, 65000.0)
    return out.tobytes()
