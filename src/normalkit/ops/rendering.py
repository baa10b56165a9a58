"""The render operation: a mesh file or a built-in scene, drawn with per-pixel normals (see
:mod:`normalkit.ops.maps` for the shape of an operation)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..catalog import FRAMES
from ..errors import NormalkitError
from ..generate.options import GREEN
from ..options import Options, option
from ._files import check_output, naming
from ._result import Result

PathLike = str | os.PathLike
COLOUR_SUFFIXES = (".png", ".tga", ".tif", ".tiff")
AOV_SUFFIXES = (".npy", ".exr")
#: the renderer's names, spelled here so that declaring the options does not import it (a test compares them)
SHADINGS = ("phong", "pbr")
NORMALS = ("normal-mapped", "flat", "vertex", "world-space")
TONE_MAPPINGS = ("neutral", "aces", "none")
AOV_CHOICES = ("normal", "tangent", "bitangent", "uv", "normal-map", "diffuse", "specular")
WALLS = ("brick-wall", "brick-wall-geometry")  # a longer wall: the scene itself grows (see scenes.builtin)


def vector(text: str, count: int, what: str) -> Any:
    """``count`` finite comma-separated numbers, or a NormalkitError naming ``what``."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise NormalkitError(f"{what}: expected {count} finite comma-separated numbers, got {text!r}", option=what)
    return values


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise NormalkitError(f"size: expected WIDTHxHEIGHT, got {text[:40]!r}", option="size") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise NormalkitError(f"size: width and height must be 1 to 16384, got {text[:40]!r}", option="size")
    return w, h


def parse_camera(text: str) -> Any:
    parts = text.split(":")
    if len(parts) != 2:
        raise NormalkitError(f"camera: expected EX,EY,EZ:TX,TY,TZ, got {text[:60]!r}", option="camera")
    eye, target = vector(parts[0], 3, "camera"), vector(parts[1], 3, "camera")
    if eye == target:
        raise NormalkitError(f"camera {text!r}: the eye and the target are the same point", option="camera")
    return eye, target


def parse_light(text: str) -> tuple[str, Any, float | None]:
    """A light: (kind, vector, intensity or None for the default of the lighting model)."""
    kind, _, rest = text.partition(":")
    parts = rest.split(":")
    usage = f"light: expected dir:X,Y,Z or point:X,Y,Z[:INTENSITY] with finite numbers, got {text[:60]!r}"
    if kind not in ("dir", "point") or len(parts) > 2:
        raise NormalkitError(usage, option="light")
    try:
        xyz = vector(parts[0], 3, "light")
        intensity = float(parts[1]) if len(parts) > 1 else None
    except (ValueError, NormalkitError):
        raise NormalkitError(usage, option="light") from None
    if intensity is not None and not (0 <= intensity < float("inf")):
        raise NormalkitError(f"light {text!r}: intensity must be a finite number >= 0", option="light")
    if kind == "dir" and not any(xyz):
        raise NormalkitError(f"light {text!r}: a direction cannot be zero", option="light")
    return ("directional" if kind == "dir" else "point", xyz, intensity)


def parse_background(text: str) -> tuple[float, float, float] | None:
    """transparent (None), or a CSS colour (a name, #rgb, #rrggbb, rgb(...)) as sRGB in [0, 1]."""
    if text.strip().lower() == "transparent":
        return None
    from PIL import ImageColor

    try:
        rgb = ImageColor.getrgb(text.strip())
    except ValueError:
        raise NormalkitError(f"background: expected transparent or a CSS colour (black, #202020, rgb(32,32,32)), "
                             f"got {text[:40]!r}", option="background") from None
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0)


def check_shading(text: str) -> None:
    """The lighting model; the normal sources that it used to name moved to ``normals``."""
    if text in NORMALS:
        raise NormalkitError(f"shading: {text!r} is a normal source now: use --normals {text}", option="shading")
    if text not in SHADINGS:
        raise NormalkitError(f"shading: expected pbr or phong, got {text[:20]!r}", option="shading")


@dataclass(frozen=True)
class RenderOptions(Options):
    """How ``render`` draws a scene (docs/conventions.md for the frame rule and the units)."""

    operation = "render"
    size: str = option("960x540", "image size, each side 1 to 16384", metavar="WxH", validate=parse_size)
    source_y: str | None = option(None, "convention of --normal-map (default: its tag, else opengl)",
                                  choices=GREEN, flag="--from")
    uv_scale: float = option(1.0, "repeat the textures S times (brick-wall: a wall S times longer, still 2 "
                             "triangles)", lo=0, lo_open=True, hi=1000, metavar="S")
    camera: str | None = option(None, "EX,EY,EZ:TX,TY,TZ (default: the scene's own view)", metavar="EYE:TARGET",
                                validate=parse_camera)
    fov: float | None = option(None, "vertical field of view (perspective; default 40)", lo=0, hi=180,
                               lo_open=True, hi_open=True, unit="degrees", metavar="DEG", exclusive="lens")
    ortho: float | None = option(None, "orthographic: world units above and below the target", lo=0, lo_open=True,
                                 metavar="HALF_HEIGHT", exclusive="lens")
    light: tuple[str, ...] | None = option(
        None, "a light (repeat for several); dir points toward the light (default: the file's lights, else one "
        "from upper left). pbr units: lux for dir (default 2), candela for point (default 1)",
        metavar="dir:X,Y,Z|point:X,Y,Z[:I]", validate=parse_light)
    shading: str | None = option(None, "lighting: pbr (glTF metallic-roughness, the default for files whose "
                                 "materials are: glTF, FBX, USD) or phong (the lecture's Blinn-Phong, the default for "
                                 "the built-in scenes, .obj/.mtl and .ply)",
                                 metavar="{pbr,phong}", validate=check_shading)
    normals: str = option("normal-mapped", "where the shading normal comes from; world-space uses the map as world "
                          "normals: the lecture's wrong way", choices=NORMALS)
    environment: str = option("studio", "pbr: image-based light from the built-in studio, none, or an "
                              "equirectangular .hdr/.exr", metavar="studio|none|FILE")
    exposure: float = option(0.0, "multiply the light by 2^EV before tone mapping", lo=-30, hi=30, metavar="EV")
    tone_mapping: str | None = option(None, "neutral (Khronos PBR Neutral, the default for pbr), aces, or none (the "
                                      "default for phong)", choices=TONE_MAPPINGS)
    frame: str = option("mikktspace", "how the pixel stage rebuilds T, B, N (docs/conventions.md)", choices=FRAMES)
    aov: str | None = option(None, "write this quantity as float32 instead of colour", choices=AOV_CHOICES)
    samples: int = option(4, "MSAA samples (colour only; 1: none)", lo=1, hi=16, metavar="N")
    energy_compensation: bool = option(False, "pbr: give back the energy single-scattering GGX loses on rough "
                                              "metals (multiple scattering, as Filament; off: glTF's model)")
    specular_aa: bool = option(False, "pbr: widen highlights where the surface curves faster than a pixel (geometric "
                                      "specular anti-aliasing, as three.js ships it; off: glTF's model)")
    background: str = option("transparent", "transparent (PNG, TIFF and TGA keep straight alpha, edges included), or "
                             "a CSS colour to composite over: black, #202020, rgb(32,32,32)", metavar="COLOR",
                             validate=parse_background)


def _unknown_scene(name: str) -> NormalkitError:
    import difflib

    from .. import scenes

    close = difflib.get_close_matches(name, scenes.BUILTIN, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return NormalkitError(f"SCENE {name!r}: neither a mesh file nor a built-in scene (built-ins: "
                          f"{', '.join(scenes.BUILTIN)}){hint}", file=name)


def load_render_scene(name: str, *, uv_scale: float = 1.0, normal_map: bool = False,
                      notes: list[str] | None = None) -> tuple[Any, Any]:
    """A built-in scene by name, or a mesh file made ready to draw, and the built-in's camera (or None).

    Missing normals are computed; missing tangents are computed (MikkTSpace) only for meshes whose material
    has a normal map, or for every mesh with UVs when ``normal_map`` (a map given for all of them). What was
    computed is said once, in ``notes``. ``uv_scale`` makes the built-in walls that many times longer.
    """
    from .. import scenes

    if name in scenes.BUILTIN:
        return scenes.builtin(name, uv_scale=uv_scale), scenes.CAMERAS.get(name)
    if not Path(name).suffix and not Path(name).exists():
        raise _unknown_scene(name)
    from ..io import load_scene
    from ..mesh import vertex_normals
    from ..tangents import compute_tangents
    from .meshes import each_primitive, tangent_uv_set

    scene = load_scene(name)
    made: dict[str, list[str]] = {"normals": [], "MikkTSpace tangents": []}

    def ready(mesh: Any) -> Any:
        if mesh.normals is None:
            mesh = mesh.with_(normals=vertex_normals(mesh.positions, mesh.faces))
            made["normals"].append(mesh.name)
        mat = scene.materials[mesh.material] if mesh.material is not None else None
        mapped = normal_map or (mat is not None and mat.normal_texture is not None)
        if mapped and mesh.tangents is None and mesh.uvs:
            with naming(name):  # from the UV set the normal texture reads
                mesh, _ = compute_tangents(mesh, uv_set=tangent_uv_set(scene, mesh))
            made["MikkTSpace tangents"].append(mesh.name)
        return mesh

    each_primitive(scene, ready)
    for what, names in made.items():
        if names and notes is not None:
            shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
            notes.append(f"{name}: computed {what} for {len(names)} mesh(es) that had none in the file: {shown}")
    return scene, None


def _use_texture(scene: Any, path: PathLike, what: str, *, normal: bool, y: str | None = None) -> list[str]:
    """Put the image at ``path`` on every material (as its normal map or base colour); the warnings of reading it."""
    from ..codec import encode
    from ..io import read_image, read_normal_map
    from ..scene import ImageData, Material, TextureRef
    from .maps import convention_warnings

    warnings: list[str] = []
    with naming(what):
        if normal:
            n, declared = read_normal_map(path, y=y)  # in normalkit's Y+, whatever the file's convention
            warnings = convention_warnings(n, path, declared, y)
            pixels = encode(n, bits=16)
        else:
            pixels = read_image(path).pixels
            if pixels.dtype not in ("uint8", "uint16") or pixels.ndim == 3 and pixels.shape[2] not in (1, 3, 4):
                raise NormalkitError(f"{path}: a colour texture needs 8 or 16-bit grey, RGB or RGBA pixels",
                                     file=str(path))
    scene.images.append(ImageData(b"", "image/png", Path(path).name, pixels))
    if not scene.materials:
        scene.materials.append(Material())
    for inst in scene.instances:
        if inst.mesh.material is None:
            inst.mesh = inst.mesh.with_(material=0)
    for mat in scene.materials:
        if normal:
            keep = mat.normal_texture or TextureRef(0)
            mat.normal_texture = TextureRef(len(scene.images) - 1, texcoord=keep.texcoord, uv_scale=keep.uv_scale,
                                            offset=keep.offset, rotation=keep.rotation)
        else:
            keep = mat.base_color_texture or mat.normal_texture or TextureRef(0)
            mat.base_color_texture = TextureRef(len(scene.images) - 1, uv_scale=keep.uv_scale)
    return warnings


def _unsupported_note(scene: Any, name: str) -> list[str]:
    """Which of the file's features are not drawn (material extensions and others)."""
    if scene.document is None:
        return []
    from ..io.gltf import unsupported_features

    found = unsupported_features(scene)
    if not found:
        return []
    parts = [f"{ext} ({', '.join(where[:3])}{' ...' if len(where) > 3 else ''})" for ext, where in found.items()]
    return [f"{name}: drawn without these unsupported glTF extensions: {'; '.join(parts)}"]


def _facing_camera(scene: Any, size: tuple[int, int], fov: float = 40.0) -> Any:
    """A camera on +Z that fits the scene's width and height into the image, with a 10 % margin."""
    import numpy as np

    from ..render import Camera

    lo, hi = scene.bounds()
    half_w, half_h = (hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2
    t = np.tan(np.radians(fov) / 2)
    dist = 1.1 * max(half_h / t, half_w / (t * size[0] / size[1])) + hi[2]
    centre = (lo + hi) / 2
    return Camera(eye=(float(centre[0]), float(centre[1]), float(dist)),
                  target=(float(centre[0]), float(centre[1]), float(centre[2])), fov=fov)


def _environment(text: str) -> Any:
    """studio (built in), none, or an equirectangular .hdr/.exr file (read and checked)."""
    if text in ("studio", "none"):
        return None if text == "none" else "studio"
    from ..environment import read_environment

    with naming("environment"):
        return read_environment(text)


def render(scene: str, output: PathLike, options: RenderOptions = RenderOptions(), *,  # noqa: B008
           normal_map: PathLike | None = None, albedo: PathLike | None = None, overwrite: bool = False) -> Result:
    """Render a mesh file or a built-in scene (``rocks-sphere``, ``brick-wall``, ``cube`` ...) to ``output``:
    colour (.png/.tga/.tif) or, with ``aov``, float data (.npy/.exr). ``normal_map`` and ``albedo`` replace
    every material's textures."""
    options = RenderOptions.of(options)  # the options, or a mapping of them by name
    import numpy as np

    from ..io import write_image
    from ..render import Camera, Renderer, RenderSettings, frame_bounds

    o = options
    check_output(output, suffixes=AOV_SUFFIXES if o.aov else COLOUR_SUFFIXES, overwrite=overwrite)
    size = parse_size(o.size)
    eye_target = parse_camera(o.camera) if o.camera else None
    lights = [parse_light(t) for t in o.light] if o.light else None
    environment = _environment(o.environment)  # read before the (slow) load and render
    notes: list[str] = []
    warnings: list[str] = []

    the_scene, cam = load_render_scene(scene, uv_scale=o.uv_scale, normal_map=normal_map is not None, notes=notes)
    if o.uv_scale != 1.0 and scene not in WALLS:  # elsewhere the textures repeat
        for mat in the_scene.materials:
            for ref in (mat.normal_texture, mat.base_color_texture):
                if ref is not None:
                    ref.uv_scale = (ref.uv_scale[0] * o.uv_scale, ref.uv_scale[1] * o.uv_scale)
    if normal_map is not None:
        if not any(inst.mesh.uvs for inst in the_scene.instances):
            raise NormalkitError(f"normal_map: {scene} has no texture coordinates (UVs), so a normal map "
                                 "cannot be placed on it", option="normal_map")
        warnings += _use_texture(the_scene, normal_map, "normal_map", normal=True, y=o.source_y)
        bare = [inst.mesh.name for inst in the_scene.instances if not inst.mesh.uvs]
        if bare:
            notes.append(f"normal_map: {len(bare)} mesh(es) without UVs are drawn without it: {', '.join(bare[:5])}")
    if albedo is not None:
        _use_texture(the_scene, albedo, "albedo", normal=False)
    camera = Camera(eye=eye_target[0], target=eye_target[1]) if eye_target else None
    if camera is None and cam is not None and not (scene in WALLS and o.uv_scale != 1.0):
        camera = Camera(eye=cam[0], target=cam[1])
    if camera is None and scene in WALLS:  # a wall made longer by uv_scale: fit its width and height
        camera = _facing_camera(the_scene, size)
    if camera is None:
        camera = frame_bounds(*the_scene.bounds(), elevation=15.0)
    if o.ortho is not None:
        camera.ortho = o.ortho
    if o.fov is not None:
        camera.fov = o.fov
    shading = o.shading or the_scene.shading  # the file's materials decide (Scene.shading), whatever the format
    settings = RenderSettings(size=size, camera=camera, shading=shading, normals=o.normals, frame=o.frame,
                              aov=o.aov, samples=o.samples, environment=environment, exposure=o.exposure,
                              tone_mapping=o.tone_mapping, background=parse_background(o.background),
                              energy_compensation=o.energy_compensation, specular_aa=o.specular_aa)
    if lights:
        from ..render import Light, default_lights

        key = default_lights(shading)[0].intensity  # lux in the pbr path
        settings.lights = [Light(kind=k, vector=v, intensity=i if i is not None else key if k == "directional"
                                 else 1.0) for k, v, i in lights]
    elif the_scene.lights:
        notes.append(f"{scene}: lit by its {len(the_scene.lights)} KHR_lights_punctual light(s)"
                     + (" (the first 8)" if len(the_scene.lights) > 8 else ""))
    notes += _unsupported_note(the_scene, scene)
    if shading == "phong" and the_scene.shading == "pbr":
        notes.append(f"{scene}: --shading phong ignores metalness, roughness and the environment")
    with naming(scene):
        result = Renderer().render(the_scene, settings)
    if o.aov:
        data = np.where(result.mask[..., None], result.pixels[..., :3], np.nan).astype(np.float32)
        path = write_image(output, data, overwrite=overwrite)
    else:
        path = write_image(output, result.pixels, compression=6, overwrite=overwrite)
    mapped = any(inst.mesh.uvs and inst.mesh.tangents is not None and inst.mesh.material is not None
                 and the_scene.materials[inst.mesh.material].normal_texture is not None
                 for inst in the_scene.instances)
    what = o.aov or (f"{shading}, " + (o.normals if o.normals != "normal-mapped" or mapped else
                                       "vertex normals: no mesh has a normal map"))
    return Result(outputs=[Path(path)], notes=notes, warnings=warnings, data=result,
                  summary=f"wrote {output} ({size[0]}x{size[1]}, {what})")

