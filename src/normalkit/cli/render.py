"""Commands that draw or serve: render, demo, studio, compile."""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path
from typing import IO

from ..errors import NormalkitError
from ._common import about, check_output, number, vector, whole

COLOUR_SUFFIXES = (".png", ".tga", ".tif", ".tiff")
AOV_SUFFIXES = (".npy", ".exr")


def _parse_light(text: str) -> tuple[str, tuple[float, float, float], float | None]:
    """--light: (kind, vector, intensity or None for the default of the lighting model)."""
    kind, _, rest = text.partition(":")
    parts = rest.split(":")
    usage = f"--light: expected dir:X,Y,Z or point:X,Y,Z[:INTENSITY] with finite numbers, got {text!r}"
    if kind not in ("dir", "point") or len(parts) > 2:
        raise NormalkitError(usage)
    try:
        xyz = vector(parts[0], 3, "--light")
        intensity = float(parts[1]) if len(parts) > 1 else None
    except (ValueError, NormalkitError):
        raise NormalkitError(usage) from None
    if intensity is not None and not (0 <= intensity < float("inf")):
        raise NormalkitError(f"--light {text!r}: intensity must be a finite number >= 0")
    if kind == "dir" and not any(xyz):
        raise NormalkitError(f"--light {text!r}: a direction cannot be zero")
    return ("directional" if kind == "dir" else "point", xyz, intensity)


def _shading(text: str) -> str:
    """--shading: the lighting model; the normal sources that it used to name moved to --normals."""
    if text in ("normal-mapped", "flat", "vertex", "world-space"):
        raise argparse.ArgumentTypeError(f"{text!r} is a normal source now: use --normals {text}")
    if text not in ("pbr", "phong"):
        raise argparse.ArgumentTypeError(f"expected pbr or phong, got {text!r}")
    return text


def _environment(text: str):
    """--environment: studio (built in), none, or an equirectangular .hdr/.exr file (read and checked now)."""
    if text in ("studio", "none"):
        return None if text == "none" else "studio"
    from ..environment import read_environment

    return read_environment(text)


def _unsupported_note(scene, name: str, err: IO[str]) -> None:
    """Say once which of the file's features are not drawn (material extensions and others)."""
    if scene.document is None:
        return
    from ..io.gltf import unsupported_features

    found = unsupported_features(scene)
    if found:
        parts = [f"{ext} ({', '.join(where[:3])}{' ...' if len(where) > 3 else ''})" for ext, where in found.items()]
        print(f"note: {name}: drawn without these unsupported glTF extensions: {'; '.join(parts)}", file=err)


def _parse_camera(text: str):
    from ..render import Camera

    parts = text.split(":")
    if len(parts) != 2:
        raise NormalkitError(f"--camera: expected EX,EY,EZ:TX,TY,TZ, got {text!r}")
    eye, target = vector(parts[0], 3, "--camera"), vector(parts[1], 3, "--camera")
    if eye == target:
        raise NormalkitError(f"--camera {text!r}: the eye and the target are the same point")
    return Camera(eye=eye, target=target)


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise NormalkitError(f"--size: expected WIDTHxHEIGHT, got {text!r}") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise NormalkitError(f"--size: width and height must be 1 to 16384, got {text!r}")
    return w, h


def _unknown_scene(name: str) -> NormalkitError:
    import difflib

    from .. import scenes

    close = difflib.get_close_matches(name, scenes.BUILTIN, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return NormalkitError(f"SCENE {name!r}: neither a mesh file nor a built-in scene (built-ins: "
                          f"{', '.join(scenes.BUILTIN)}){hint}")


def load_render_scene(name: str, *, uv_scale: float = 1.0, normal_map: bool = False, log: IO[str] | None = None):
    """A built-in scene by name, or a mesh file made ready to draw.

    Missing normals are computed; missing tangents are computed (MikkTSpace) only for meshes whose material
    has a normal map, or for every mesh with UVs when ``normal_map`` (a map given for all of them). What was
    computed is said once. ``uv_scale`` makes the built-in walls that many times longer.
    """
    from .. import scenes

    if name in scenes.BUILTIN:
        return scenes.builtin(name, uv_scale=uv_scale), scenes.CAMERAS.get(name)
    if not Path(name).suffix and not Path(name).exists():
        raise _unknown_scene(name)
    from ..io import load_scene
    from ..mesh import vertex_normals
    from ..tangents import compute_tangents

    scene = load_scene(name)
    done: dict = {}
    made_normals: list[str] = []
    made_tangents: list[str] = []
    for inst in scene.instances:
        key = inst.source if inst.source != (-1, -1) else id(inst.mesh)
        if key in done:
            inst.mesh = done[key]
            continue
        mesh = inst.mesh
        if mesh.normals is None:
            mesh = mesh.with_(normals=vertex_normals(mesh.positions, mesh.faces))
            made_normals.append(mesh.name)
        mat = scene.materials[mesh.material] if mesh.material is not None else None
        mapped = normal_map or (mat is not None and mat.normal_texture is not None)
        if mapped and mesh.tangents is None and mesh.uvs:
            with about(name):
                mesh, _ = compute_tangents(mesh)
            made_tangents.append(mesh.name)
        done[key] = inst.mesh = mesh
    if log is not None:
        for what, names in (("normals", made_normals), ("MikkTSpace tangents", made_tangents)):
            if names:
                shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
                print(f"note: {name}: computed {what} for {len(names)} mesh(es) that had none in the file: "
                      f"{shown}", file=log)
    return scene, None


def _use_texture(scene, path: str, option: str, *, normal: bool) -> None:
    """Put the image at ``path`` on every material (as its normal map or base colour)."""
    from ..codec import encode
    from ..io import read_image, read_normal_map
    from ..scene import ImageData, Material, TextureRef

    with about(option):
        if normal:
            n, _ = read_normal_map(path)  # in normalkit's Y+, whatever the file's convention
            pixels = encode(n, bits=16)
        else:
            pixels = read_image(path).pixels
            if pixels.dtype not in ("uint8", "uint16") or pixels.ndim == 3 and pixels.shape[2] not in (1, 3, 4):
                raise NormalkitError(f"{path}: a colour texture needs 8 or 16-bit grey, RGB or RGBA pixels")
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


def cmd_render(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from ..io import write_image
    from ..render import Camera, Renderer, RenderSettings, frame_bounds

    check_output(args.output, suffixes=AOV_SUFFIXES if args.aov else COLOUR_SUFFIXES, force=args.force,
                 what="-o (an AOV is float data)" if args.aov else "-o")
    size = _parse_size(args.size)  # every option is checked before the (slow) load and render
    camera = _parse_camera(args.camera) if args.camera else None
    lights = [_parse_light(t) for t in args.light] if args.light else None
    environment = _environment(args.environment)

    walls = ("brick-wall", "brick-wall-geometry")  # a longer wall: the scene itself grows (see scenes.builtin)
    scene, cam = load_render_scene(args.scene, uv_scale=args.uv_scale, normal_map=bool(args.normal_map), log=err)
    if args.uv_scale != 1.0 and args.scene not in walls:  # elsewhere the textures repeat
        for mat in scene.materials:
            for ref in (mat.normal_texture, mat.base_color_texture):
                if ref is not None:
                    ref.uv_scale = (ref.uv_scale[0] * args.uv_scale, ref.uv_scale[1] * args.uv_scale)
    if args.normal_map:
        if not any(inst.mesh.uvs for inst in scene.instances):
            raise NormalkitError(f"--normal-map: {args.scene} has no texture coordinates (UVs), so a normal map "
                                 "cannot be placed on it")
        _use_texture(scene, args.normal_map, "--normal-map", normal=True)
        bare = [inst.mesh.name for inst in scene.instances if not inst.mesh.uvs]
        if bare:
            print(f"note: --normal-map: {len(bare)} mesh(es) without UVs are drawn without it: "
                  f"{', '.join(bare[:5])}", file=err)
    if args.albedo:
        _use_texture(scene, args.albedo, "--albedo", normal=False)
    if camera is None and cam is not None and not (args.scene in walls and args.uv_scale != 1.0):
        camera = Camera(eye=cam[0], target=cam[1])
    if camera is None and args.scene in walls:  # a wall made longer by --uv-scale: fit its width and height
        camera = _facing_camera(scene, size)
    if camera is None:
        camera = frame_bounds(*scene.bounds(), elevation=15.0)
    if args.ortho is not None:
        camera.ortho = args.ortho
    if args.fov is not None:
        camera.fov = args.fov
    gltf = Path(args.scene).suffix.lower() in (".gltf", ".glb")
    shading = args.shading or ("pbr" if gltf else "phong")
    settings = RenderSettings(size=size, camera=camera, shading=shading, normals=args.normals, frame=args.frame,
                              aov=args.aov, samples=args.samples, environment=environment, exposure=args.exposure,
                              tone_mapping=args.tone_mapping)
    if lights:
        from ..render import Light, default_lights

        key = default_lights(shading)[0].intensity  # lux in the pbr path
        settings.lights = [Light(kind=k, vector=v, intensity=i if i is not None else key if k == "directional"
                                 else 1.0) for k, v, i in lights]
    elif scene.lights:
        print(f"note: {args.scene}: lit by its {len(scene.lights)} KHR_lights_punctual light(s)"
              + (" (the first 8)" if len(scene.lights) > 8 else ""), file=err)
    _unsupported_note(scene, args.scene, err)
    if shading == "phong" and gltf:
        print(f"note: {args.scene}: --shading phong ignores metalness, roughness and the environment", file=err)
    with about(args.scene):
        result = Renderer().render(scene, settings)
    if args.aov:
        data = np.where(result.mask[..., None], result.pixels[..., :3], np.nan).astype(np.float32)
        write_image(args.output, data, overwrite=args.force)
    else:
        write_image(args.output, result.pixels, compression=6, overwrite=args.force)
    mapped = any(inst.mesh.uvs and inst.mesh.tangents is not None and inst.mesh.material is not None
                 and scene.materials[inst.mesh.material].normal_texture is not None for inst in scene.instances)
    what = args.aov or (f"{shading}, " + (args.normals if args.normals != "normal-mapped" or mapped else
                                          "vertex normals: no mesh has a normal map"))
    print(f"wrote {args.output} ({size[0]}x{size[1]}, {what})", file=out)
    return 0


def _facing_camera(scene, size: tuple[int, int], fov: float = 40.0):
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


def cmd_demo(args, out: IO[str], err: IO[str]) -> int:
    from ..demo import run_demo

    folder = Path(args.output)
    if folder.exists() and not folder.is_dir():
        raise NormalkitError(f"-o {folder}: exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not args.force:
        raise NormalkitError(f"-o {folder}: folder is not empty; use --force to replace the demo's files in it")
    index = run_demo(folder, size=args.size, log=err)
    print(f"demo written: {index}", file=out)
    return 0


def cmd_studio(args, out: IO[str], err: IO[str]) -> int:
    from ..web.app import serve
    from ..web.session import Session

    if not _is_loopback(args.host):
        print(f"warning: --host {args.host}: anyone who can reach this machine on that network can use the studio",
              file=err)
    session = Session(args.images)  # the command line's images are read (and refused) before the server starts

    def ready(port: int) -> None:
        shown = f"[{args.host}]" if ":" in args.host else args.host
        url = f"http://{shown}:{port}/"
        print(f"normalkit studio on {url} (Ctrl-C to stop)", file=out, flush=True)
        if args.open:
            import webbrowser

            webbrowser.open(url)

    try:
        serve(session, host=args.host, port=args.port, ready=ready)
    finally:
        session.close()
    return 0


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def cmd_compile(args, out: IO[str], err: IO[str]) -> int:
    from .._warmup import warm_up

    seconds = warm_up(log=err)
    print(f"kernels compiled and cached ({seconds:.1f} s)", file=out)
    return 0


def add_parsers(sub) -> None:
    r = sub.add_parser("render", help="render a mesh file or a built-in scene with per-pixel normals",
                       epilog="examples:\n  normalkit render rocks-sphere -o sphere.png --light dir:-0.6,0.7,0.6\n"
                              "  normalkit render DamagedHelmet.glb -o helmet.png --exposure 0.5\n"
                              "  normalkit render brick-wall -o wall.png --uv-scale 3\n"
                              "  normalkit render model.glb -o n.npy --aov normal --ortho 1.2")
    r.add_argument("scene", metavar="SCENE", help="a .gltf/.glb/.obj/.ply file, or rocks-sphere, brick-wall, "
                   "brick-wall-geometry, cube")
    r.add_argument("-o", "--output", required=True, help=".png/.tga/.tif (colour) or .npy/.exr (an AOV, float)")
    r.add_argument("--size", default="960x540", metavar="WxH", help="image size, each side 1 to 16384")
    r.add_argument("--normal-map", metavar="MAP", help="use this normal map on every material")
    r.add_argument("--albedo", metavar="TEX", help="use this base-colour texture on every material")
    r.add_argument("--uv-scale", type=number(lo=0, lo_open=True, hi=1000), default=1.0, metavar="S",
                   help="repeat the textures S times (brick-wall: a wall S times longer, still 2 triangles)")
    r.add_argument("--camera", metavar="EYE:TARGET", help="EX,EY,EZ:TX,TY,TZ (default: the scene's own view)")
    lens = r.add_mutually_exclusive_group()
    lens.add_argument("--fov", type=number(lo=0, hi=180, lo_open=True, hi_open=True), metavar="DEG",
                      help="vertical field of view in degrees (perspective; default 40)")
    lens.add_argument("--ortho", type=number(lo=0, lo_open=True), metavar="HALF_HEIGHT",
                      help="orthographic: world units above and below the target")
    r.add_argument("--light", action="append", metavar="dir:X,Y,Z|point:X,Y,Z[:I]",
                   help="a light (repeat for several); dir points toward the light (default: the file's lights, else "
                        "one from upper left). pbr units: lux for dir (default 2), candela for point (default 1)")
    r.add_argument("--shading", type=_shading, metavar="{pbr,phong}",
                   help="lighting: pbr (glTF metallic-roughness, the default for .gltf/.glb) or phong (the lecture's "
                        "Blinn-Phong, the default for the built-in scenes and .obj/.ply)")
    r.add_argument("--normals", choices=("normal-mapped", "flat", "vertex", "world-space"), default="normal-mapped",
                   help="where the shading normal comes from; world-space uses the map as world normals: the "
                        "lecture's wrong way")
    r.add_argument("--environment", default="studio", metavar="studio|none|FILE",
                   help="pbr: image-based light from the built-in studio, none, or an equirectangular .hdr/.exr")
    r.add_argument("--exposure", type=number(lo=-30, hi=30), default=0.0, metavar="EV",
                   help="multiply the light by 2^EV before tone mapping")
    r.add_argument("--tone-mapping", choices=("neutral", "aces", "none"),
                   help="neutral (Khronos PBR Neutral, the default for pbr), aces, or none (the default for phong)")
    r.add_argument("--frame", choices=("mikktspace", "orthonormal"), default="mikktspace",
                   help="how the pixel stage rebuilds T, B, N (docs/conventions.md)")
    r.add_argument("--aov", choices=("normal", "tangent", "bitangent", "uv", "normal-map", "diffuse", "specular"),
                   help="write this quantity as float32 instead of colour")
    r.add_argument("--samples", type=whole(lo=0, hi=16), default=4, metavar="N", help="MSAA samples (colour only)")
    r.add_argument("--force", action="store_true", help="replace an existing output file")
    r.set_defaults(func=cmd_render)

    st = sub.add_parser("studio", help="a normal-map workbench in the browser, with a live 3D preview",
                        epilog="example:\n  normalkit studio photo.jpg --open     # http://127.0.0.1:8765/")
    st.add_argument("images", nargs="*", metavar="IMAGE", help="images to start with (rocks and bricks are built in)")
    st.add_argument("--host", default="127.0.0.1", help="address to listen on (this machine only by default)")
    st.add_argument("--port", type=whole(lo=0, hi=65535), default=8765, help="port (0: any free one)")
    st.add_argument("--open", action="store_true", help="open the page in the default browser")
    st.set_defaults(func=cmd_studio)

    d = sub.add_parser("demo", help="the lecture's figures, on built-in content",
                       epilog="example:\n  normalkit demo -o demo-out     # then open demo-out/index.html")
    d.add_argument("-o", "--output", default="demo-out", help="folder (made if missing)")
    d.add_argument("--size", type=whole(lo=64, hi=4096), default=512, help="texture size in texels")
    d.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    d.set_defaults(func=cmd_demo)

    c = sub.add_parser("compile", help="compile and cache the kernels now (otherwise the first run does it)")
    c.set_defaults(func=cmd_compile)
