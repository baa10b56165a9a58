"""The ``normalkit`` command line: thin shells over the public API.

Exit status: 0 success, 1 some files of a batch failed, 2 bad input or usage.
Heavy imports happen inside the subcommand that needs them, so ``normalkit --help`` is instant.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from . import __version__
from .errors import NormalkitError

KERNEL_CHOICES = ("central", "sobel", "sobel5", "scharr", "prewitt")
SOURCE_CHOICES = ("luminance", "average", "max", "min", "r", "g", "b", "alpha")


# ---------------------------------------------------------------- jobs (one file in, one file out)
def _generate_job(src: Path, dst: Path, *, args: argparse.Namespace) -> Path:
    import threading

    from .io import FLOAT_SUFFIXES, convention_meta, read_image, write_image

    integer = dst.suffix.lower() not in FLOAT_SUFFIXES  # quantised in the same pass as the normals
    # load numba and the kernel while the image decodes (see generate.preload)
    loader = threading.Thread(target=_preload, args=(args.bits if integer else None,), daemon=True)
    loader.start()
    image = read_image(src)
    loader.join()
    from .generate import height_from_image, normals_from_height

    if image.pixels.ndim == 2 and not (args.invert or args.blur or args.dequantize):
        height = image.pixels  # grey: the kernel reads uint8/uint16 directly, no float copy
    else:
        height = height_from_image(image.pixels, source=args.source, invert=args.invert, blur=args.blur,
                                   dequantize=args.dequantize, edges=args.edges)
    scales = None
    if args.detail:
        scales = args.detail
    elif args.scales:
        scales = _float_list(args.scales, "--scales")
    result = normals_from_height(height, strength=args.strength, kernel=args.kernel, edges=args.edges,
                                 scales=scales, min_z=args.min_z, y=args.y,
                                 bits=args.bits if integer else None, dither=args.dither)
    return write_image(dst, result, compression=args.compression, meta=convention_meta(args.y),
                       overwrite=args.force)


def _preload(bits: int | None) -> None:
    from .generate import preload

    preload(bits=bits)


def _convert_job(src: Path, dst: Path, *, args: argparse.Namespace) -> Path:
    from .io import read_normal_map, write_normal_map

    normals, _ = read_normal_map(src, y=args.source_y, normalize=args.renormalize)
    return write_normal_map(dst, normals, bits=args.bits, y=args.to, compression=args.compression,
                            overwrite=args.force)


def _float_list(text: str, name: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise NormalkitError(f"{name}: expected comma-separated numbers, got {text!r}") from None


def _run_many(job, inputs: list[str], output: str, suffix: str, args, stderr: IO[str]) -> int:
    """One input to one file, or many inputs into the folder ``output`` (in parallel processes)."""
    from ._batch import expand_inputs, run_batch

    paths = expand_inputs(inputs)
    bound = functools.partial(job, args=args)
    if len(paths) == 1 and not Path(output).is_dir():
        bound(paths[0], Path(output))
        return 0
    out_dir = Path(output)
    if not out_dir.is_dir():
        raise NormalkitError(f"{out_dir}: with several inputs, -o must name an existing folder")
    pairs = [(p, out_dir / f"{p.stem}_normal{suffix}") for p in paths]
    return 1 if run_batch(bound, pairs, stderr=stderr) else 0


# ---------------------------------------------------------------- subcommands
def cmd_generate(args, out: IO[str], err: IO[str]) -> int:
    return _run_many(_generate_job, args.inputs, args.output, args.ext, args, err)


def cmd_convert(args, out: IO[str], err: IO[str]) -> int:
    return _run_many(_convert_job, args.inputs, args.output, args.ext, args, err)


def cmd_check(args, out: IO[str], err: IO[str]) -> int:
    from .io import read_normal_map
    from .maps import check_map

    raw, declared = read_normal_map(args.map, y="opengl", normalize=False)  # as stored: no flip
    report = check_map(raw).to_dict()
    report["declared"] = declared.value if declared else None
    report["file"] = str(args.map)
    if args.json:
        print(json.dumps(report), file=out)
    else:
        for key, value in report.items():
            print(f"{key:>24}: {value}", file=out)
    return 0


def cmd_blend(args, out: IO[str], err: IO[str]) -> int:
    from .io import read_normal_map, write_normal_map
    from .maps import blend

    base, _ = read_normal_map(args.base)
    detail, _ = read_normal_map(args.detail)
    write_normal_map(args.output, blend(base, detail, method=args.method), bits=args.bits, y=args.y,
                     overwrite=args.force)
    return 0


def cmd_height(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from .io import read_normal_map, write_image
    from .maps import height_from_normals, normalize_height

    normals, _ = read_normal_map(args.map, y=args.source_y)
    result = height_from_normals(normals, edges=args.edges)
    height, span = normalize_height(result.height)
    if Path(args.output).suffix.lower() in (".exr", ".npy"):
        write_image(args.output, result.height, overwrite=args.force)
    else:
        write_image(args.output, np.round(height * 65535).astype(np.uint16), overwrite=args.force)
    print(f"height range {span:.4g} texel units (use --strength {span:.4g} on the [0, 1] image); "
          f"round-trip error {result.error_deg:.3f} deg mean", file=out)
    return 0


def cmd_mips(args, out: IO[str], err: IO[str]) -> int:
    from .io import read_normal_map, write_image, write_normal_map
    from .maps import mip_chain

    normals, declared = read_normal_map(args.map, y=args.source_y)
    out_dir = Path(args.output)
    out_dir.mkdir(parents=True, exist_ok=True)
    y = args.source_y or (declared.value if declared else "opengl")
    for i, level in enumerate(mip_chain(normals, toksvig=args.toksvig)):
        h, w = level.normals.shape[:2]
        write_normal_map(out_dir / f"mip{i:02d}_{w}x{h}.png", level.normals, bits=args.bits, y=y,
                         overwrite=args.force)
        if level.variance is not None:
            import numpy as np

            v16 = np.round(np.clip(level.variance, 0, 1) * 65535).astype(np.uint16)
            write_image(out_dir / f"toksvig{i:02d}_{w}x{h}.png", v16, overwrite=args.force)
    print(f"wrote {i + 1} levels to {out_dir}", file=out)
    return 0


def cmd_tangents(args, out: IO[str], err: IO[str]) -> int:
    import time

    from .io import load_scene, write_gltf
    from .tangents import compute_tangents

    t0 = time.perf_counter()
    scene = load_scene(args.mesh)
    done = {}
    totals = {"vertices_in": 0, "vertices_out": 0, "triangles": 0, "degenerate_triangles": 0,
              "negative_w_corners": 0}
    notes: list[str] = []
    for inst in scene.instances:  # each source primitive once, even if several nodes place it
        key = inst.source if inst.source != (-1, -1) else id(inst.mesh)
        if key not in done:
            done[key], report = compute_tangents(inst.mesh, method=args.method)
            for k in totals:
                totals[k] += getattr(report, k)
            notes += [f"{inst.mesh.name}: {n}" for n in report.notes]
        inst.mesh = done[key]
    write_gltf(args.output, scene, overwrite=args.force)
    summary = {"method": args.method, **totals, "primitives": len(done), "seconds": round(time.perf_counter() - t0, 3),
               "notes": notes, "output": str(args.output)}
    if args.json:
        print(json.dumps(summary), file=out)
    else:
        for n in notes:
            print(f"note: {n}", file=err)
        print(f"{args.output}: {totals['triangles']} triangles, {totals['vertices_in']} -> {totals['vertices_out']} "
              f"vertices, {totals['negative_w_corners']} corners with w = -1, {totals['degenerate_triangles']} "
              f"degenerate triangles ({args.method}, {summary['seconds']} s)", file=out)
    return 0


def cmd_info(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from .io import load_scene

    scene = load_scene(args.mesh)
    prims = []
    for inst in scene.instances:
        m = inst.mesh
        attrs = ["POSITION"] + (["NORMAL"] if m.normals is not None else []) + \
            [f"TEXCOORD_{i}" for i in range(len(m.uvs))] + (["TANGENT"] if m.tangents is not None else [])
        prims.append({"name": m.name, "source": list(inst.source), "vertices": len(m.positions),
                      "triangles": len(m.faces), "attributes": attrs, "material": m.material,
                      "has_tangents": m.tangents is not None})
    mats = [{"name": mt.name, "double_sided": mt.double_sided,
             "normal_map": None if mt.normal_texture is None else {
                 "image": mt.normal_texture.image, "scale": mt.normal_texture.scale,
                 "texcoord": mt.normal_texture.texcoord, "uv_scale": list(mt.normal_texture.uv_scale),
                 "uv_offset": list(mt.normal_texture.offset), "uv_rotation": mt.normal_texture.rotation},
             "base_color_texture": None if mt.base_color_texture is None else mt.base_color_texture.image}
            for mt in scene.materials]
    lo, hi = scene.bounds()
    info = {"file": str(args.mesh), "primitives": prims, "materials": mats, "images": len(scene.images),
            "bounding_box": {"min": lo.tolist(), "max": hi.tolist()}}
    if args.json:
        print(json.dumps(info), file=out)
        return 0
    print(f"{args.mesh}: {len(prims)} primitive(s), {len(mats)} material(s), {len(scene.images)} image(s)", file=out)
    for p in prims:
        print(f"  {p['name']}: {p['vertices']} vertices, {p['triangles']} triangles, {', '.join(p['attributes'])}, "
              f"material {p['material']}", file=out)
    for i, mt in enumerate(mats):
        nm = mt["normal_map"]
        print(f"  material {i} {mt['name']!r}: " + ("no normal map" if nm is None else
              f"normal map image {nm['image']} scale {nm['scale']} uv set {nm['texcoord']}") +
              (", double-sided" if mt["double_sided"] else ""), file=out)
    print(f"  bounding box {np.round(lo, 4).tolist()} .. {np.round(hi, 4).tolist()}", file=out)
    return 0


def _parse_light(text: str):
    from .render import Light

    kind, _, rest = text.partition(":")
    parts = rest.split(":")
    try:
        xyz = tuple(float(v) for v in parts[0].split(","))
        intensity = float(parts[1]) if len(parts) > 1 else 1.0
    except ValueError:
        raise NormalkitError(f"--light: expected dir:X,Y,Z or point:X,Y,Z[:INTENSITY], got {text!r}") from None
    if kind not in ("dir", "point") or len(xyz) != 3:
        raise NormalkitError(f"--light: expected dir:X,Y,Z or point:X,Y,Z[:INTENSITY], got {text!r}")
    return Light(kind="directional" if kind == "dir" else "point", vector=xyz, intensity=intensity)


def _parse_camera(text: str):
    from .render import Camera

    try:
        eye, target = (tuple(float(v) for v in part.split(",")) for part in text.split(":"))
    except ValueError:
        raise NormalkitError(f"--camera: expected EX,EY,EZ:TX,TY,TZ, got {text!r}") from None
    if len(eye) != 3 or len(target) != 3:
        raise NormalkitError(f"--camera: expected EX,EY,EZ:TX,TY,TZ, got {text!r}")
    return Camera(eye=eye, target=target)


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise NormalkitError(f"--size: expected WIDTHxHEIGHT, got {text!r}") from None
    return w, h


def load_render_scene(name: str, *, uv_scale: float = 1.0, log: IO[str] | None = None):
    """A built-in scene by name, or a mesh file with tangents computed where missing (and said so).
    ``uv_scale`` makes the built-in walls that many times longer."""
    from . import scenes

    if name in scenes.BUILTIN:
        return scenes.builtin(name, uv_scale=uv_scale), scenes.CAMERAS.get(name)
    from .io import load_scene
    from .tangents import compute_tangents

    scene = load_scene(name)
    done: dict = {}
    for inst in scene.instances:
        if inst.mesh.tangents is None and inst.mesh.uvs:
            key = inst.source if inst.source != (-1, -1) else id(inst.mesh)
            if key not in done:
                done[key], report = compute_tangents(inst.mesh)
                if log is not None:
                    print(f"note: {inst.mesh.name}: no tangents in the file, computed MikkTSpace tangents", file=log)
                    for n in report.notes:
                        print(f"note: {inst.mesh.name}: {n}", file=log)
            inst.mesh = done[key]
        elif inst.mesh.normals is None:
            from .mesh import vertex_normals

            inst.mesh = inst.mesh.with_(normals=vertex_normals(inst.mesh.positions, inst.mesh.faces))
            if log is not None:
                print(f"note: {inst.mesh.name}: no normals in the file, computed them", file=log)
    return scene, None


def cmd_render(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from .io import FLOAT_SUFFIXES, read_image, read_normal_map, write_image
    from .render import Camera, Renderer, RenderSettings
    from .scene import ImageData, Material, TextureRef

    suffix = Path(args.output).suffix.lower()
    if args.aov and suffix not in FLOAT_SUFFIXES:
        raise NormalkitError(f"{args.output}: an AOV is float data; write it as .npy or .exr")
    from .io._atomic import check_writable

    check_writable(args.output, overwrite=args.force)  # fail before the (slow) render

    walls = ("brick-wall", "brick-wall-geometry")  # a longer wall: the scene itself grows (see scenes.builtin)
    scene, cam = load_render_scene(args.scene, uv_scale=args.uv_scale, log=err)
    if args.uv_scale != 1.0 and args.scene not in walls:  # elsewhere the textures repeat
        for mat in scene.materials:
            for ref in (mat.normal_texture, mat.base_color_texture):
                if ref is not None:
                    ref.uv_scale = (ref.uv_scale[0] * args.uv_scale, ref.uv_scale[1] * args.uv_scale)
    if args.normal_map:
        from .codec import encode

        n, _ = read_normal_map(args.normal_map)  # in normalkit's Y+, whatever the file's convention
        scene.images.append(ImageData(b"", "image/png", Path(args.normal_map).name, encode(n, bits=16)))
        if not scene.materials:
            scene.materials.append(Material())
        for inst in scene.instances:
            if inst.mesh.material is None:
                inst.mesh = inst.mesh.with_(material=0)
        for mat in scene.materials:
            keep = mat.normal_texture or TextureRef(0)
            mat.normal_texture = TextureRef(len(scene.images) - 1, texcoord=keep.texcoord, uv_scale=keep.uv_scale,
                                            offset=keep.offset, rotation=keep.rotation)
    if args.albedo:
        scene.images.append(ImageData(b"", "image/png", Path(args.albedo).name, read_image(args.albedo).pixels))
        for mat in scene.materials:
            keep = mat.base_color_texture or mat.normal_texture or TextureRef(0)
            mat.base_color_texture = TextureRef(len(scene.images) - 1, uv_scale=keep.uv_scale)
    camera = _parse_camera(args.camera) if args.camera else (Camera(eye=cam[0], target=cam[1]) if cam else None)
    if camera is None:
        from .render import frame_bounds

        camera = frame_bounds(*scene.bounds(), elevation=15.0)
    if args.ortho is not None:
        camera.ortho = args.ortho
    if args.fov is not None:
        camera.fov = args.fov
    settings = RenderSettings(size=_parse_size(args.size), camera=camera, shading=args.shading, frame=args.frame,
                              aov=args.aov, samples=args.samples)
    if args.light:
        settings.lights = [_parse_light(t) for t in args.light]
    result = Renderer().render(scene, settings)
    if args.aov:
        data = np.where(result.mask[..., None], result.pixels[..., :3], np.nan).astype(np.float32)
        write_image(args.output, data, overwrite=args.force)
    else:
        write_image(args.output, result.pixels, compression=6, overwrite=args.force)
    print(f"wrote {args.output} ({settings.size[0]}x{settings.size[1]}, {args.aov or args.shading})", file=out)
    return 0


def _scene_mesh(path: str, what: str):
    """All primitives of a mesh file in world space, merged into one mesh (the UV set 0 they share)."""
    from .io import load_scene
    from .mesh import merge

    scene = load_scene(path)
    meshes = [inst.mesh.transformed(inst.world) for inst in scene.instances]
    if len(meshes) == 1:
        return meshes[0]
    if len({(m.uv is None, m.normals is None) for m in meshes}) > 1:
        raise NormalkitError(f"{path}: the {what}'s primitives differ in their attributes; give them UVs and normals")
    if any((m.tangents is None) != (meshes[0].tangents is None) for m in meshes):
        meshes = [m.with_(tangents=None) for m in meshes]
    return merge(meshes, name=Path(path).stem)


def cmd_bake(args, out: IO[str], err: IO[str]) -> int:
    import time

    from .bake import bake_normals, verify_bake
    from .io import FLOAT_SUFFIXES, write_normal_map
    from .io._atomic import atomic_path, check_writable

    if not isinstance(args.size, int) or args.size <= 0:
        raise NormalkitError(f"--size: expected a positive whole number, got {args.size}")
    check_writable(args.output, overwrite=args.force)
    if args.report:
        check_writable(args.report, overwrite=args.force)
    t0 = time.perf_counter()
    low = _scene_mesh(args.low, "low-poly")
    highs = [_scene_mesh(h, "high-poly") for h in args.high]
    cage = _scene_mesh(args.cage, "cage") if args.cage else None
    load_s = time.perf_counter() - t0
    result = bake_normals(highs, low, size=args.size, extrusion=args.extrusion, max_distance=args.max_distance,
                          cage=cage, samples=args.samples, padding=args.padding, progress=err)
    rep = result.report
    for note in rep.notes:
        print(f"note: {note}", file=err)
    t = time.perf_counter()
    dst = Path(args.output)
    write_normal_map(dst, result.normals, bits=args.bits, y=args.y, overwrite=args.force)
    rep.seconds["load"] = round(load_s, 3)
    rep.seconds["write"] = round(time.perf_counter() - t, 3)
    summary = rep.to_dict()
    if args.verify:
        import numpy as np

        from .codec import decode, encode

        if dst.suffix.lower() in FLOAT_SUFFIXES:
            shown = result.normals
        else:  # check what was written: the quantised texels
            shown = decode(encode(result.normals, bits=args.bits), normalize=False)
        t = time.perf_counter()  # the low-poly and BVH the bake used: its tangents, no second BVH build
        v = verify_bake(np.asarray(shown), result.high, result.low, points=args.verify_points,
                        extrusion=rep.extrusion, max_distance=rep.max_distance, cage=cage)
        rep.seconds["verify"] = round(time.perf_counter() - t, 3)
        summary["verify"] = v.to_dict()
        print(f"verify ({v.points} points): mean {v.mean_deg:.4f} deg, p99 {v.p99_deg:.4f}, max {v.max_deg:.3f}; "
              f"near island borders ({v.border_points} points): mean {v.border_mean_deg:.4f}, "
              f"p99 {v.border_p99_deg:.4f}, max {v.border_max_deg:.3f}", file=out)
    summary["seconds"] = rep.seconds
    if args.report:
        with atomic_path(args.report, overwrite=args.force) as tmp:
            tmp.write_text(json.dumps(summary, indent=2))
    print(f"{dst}: {rep.size[0]}x{rep.size[1]}, {rep.texels_covered} texels covered, {rep.misses} misses, "
          f"{sum(rep.seconds.values()):.2f} s", file=out)
    return 0


def cmd_studio(args, out: IO[str], err: IO[str]) -> int:
    from .web.server import Studio, make_server

    image = None
    if args.image:
        from .io import read_image

        image = read_image(args.image).pixels
    studio = Studio(image, name=Path(args.image).name if args.image else "upload")
    server = make_server(studio, host=args.host, port=args.port)
    host, port = server.server_address[:2]
    host = host.decode() if isinstance(host, bytes) else host
    print(f"normalkit studio on http://{host}:{port}/ (Ctrl-C to stop)", file=out, flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        studio.close()
    return 0


def cmd_demo(args, out: IO[str], err: IO[str]) -> int:
    from .demo import run_demo

    index = run_demo(Path(args.output), size=args.size, log=err)
    print(f"demo written: {index}", file=out)
    return 0


# ---------------------------------------------------------------- parser
def _add_output_options(p: argparse.ArgumentParser, *, y_help: str) -> None:
    p.add_argument("--y", choices=("opengl", "directx"), default="opengl", help=y_help)
    p.add_argument("--bits", type=int, choices=(8, 16), default=8, help="integer output depth")
    p.add_argument("--compression", type=int, default=1, metavar="LEVEL", help="PNG zlib level 0-9")
    p.add_argument("--force", action="store_true", help="replace existing output files")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="normalkit", description="Tangent-space normal mapping toolkit")
    parser.add_argument("--version", action="version", version=f"normalkit {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("generate", help="normal map from a colour or height image")
    g.add_argument("inputs", nargs="+", metavar="INPUT", help="image file(s) or glob pattern(s)")
    g.add_argument("-o", "--output", required=True, help="output file, or folder for several inputs")
    g.add_argument("--strength", type=float, default=1.0, help="k: n ~ (-k dh/dx, -k dh/dy, 1), per texel")
    g.add_argument("--kernel", choices=KERNEL_CHOICES, default="sobel")
    g.add_argument("--blur", type=float, default=0.0, metavar="SIGMA", help="pre-blur sigma in texels")
    detail = g.add_mutually_exclusive_group()
    detail.add_argument("--detail", choices=("none", "fine", "medium", "coarse", "all"), help="detail preset")
    detail.add_argument("--scales", metavar="W1,W2,...", help="weights of detail bands (sigma 0,1,2,4..)")
    g.add_argument("--source", choices=SOURCE_CHOICES, default="luminance", help="how colour becomes height")
    g.add_argument("--invert", action="store_true", help="dark is high")
    g.add_argument("--dequantize", action="store_true", help="remove 8-bit terracing from the height")
    g.add_argument("--edges", choices=("wrap", "clamp"), default="wrap")
    g.add_argument("--min-z", type=float, default=0.0, metavar="Z", help="limit slopes so that n.z >= Z")
    g.add_argument("--dither", action="store_true", help="dither 8-bit output")
    g.add_argument("--ext", default=".png", help="output suffix in batch mode (default .png)")
    _add_output_options(g, y_help="green convention written")
    g.set_defaults(func=cmd_generate)

    c = sub.add_parser("check", help="measure a normal map and detect its green convention")
    c.add_argument("map")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=cmd_check)

    v = sub.add_parser("convert", help="change convention, depth or format of a normal map")
    v.add_argument("inputs", nargs="+", metavar="MAP")
    v.add_argument("-o", "--output", required=True)
    v.add_argument("--to", choices=("opengl", "directx"), default="opengl", help="convention written")
    v.add_argument("--from", dest="source_y", choices=("opengl", "directx"),
                   help="convention of the input (default: the file's tag, else opengl)")
    v.add_argument("--renormalize", action="store_true")
    v.add_argument("--bits", type=int, choices=(8, 16), default=8)
    v.add_argument("--compression", type=int, default=1, metavar="LEVEL")
    v.add_argument("--ext", default=".png", help="output suffix in batch mode")
    v.add_argument("--force", action="store_true")
    v.set_defaults(func=cmd_convert)

    b = sub.add_parser("blend", help="blend a detail normal map onto a base")
    b.add_argument("base")
    b.add_argument("detail")
    b.add_argument("-o", "--output", required=True)
    b.add_argument("--method", choices=("rnm", "udn", "whiteout", "linear"), default="rnm")
    _add_output_options(b, y_help="green convention written")
    b.set_defaults(func=cmd_blend)

    h = sub.add_parser("height", help="integrate a normal map into a height map")
    h.add_argument("map")
    h.add_argument("-o", "--output", required=True, help=".png (16-bit, [0,1]) or .exr/.npy (texel units)")
    h.add_argument("--edges", choices=("wrap", "mirror"), default="wrap")
    h.add_argument("--from", dest="source_y", choices=("opengl", "directx"))
    h.add_argument("--force", action="store_true")
    h.set_defaults(func=cmd_height)

    m = sub.add_parser("mips", help="write the mip chain of a normal map")
    m.add_argument("map")
    m.add_argument("-o", "--output", required=True, help="folder")
    m.add_argument("--toksvig", action="store_true", help="also write Toksvig variance maps")
    m.add_argument("--from", dest="source_y", choices=("opengl", "directx"))
    m.add_argument("--bits", type=int, choices=(8, 16), default=8)
    m.add_argument("--force", action="store_true")
    m.set_defaults(func=cmd_mips)

    t = sub.add_parser("tangents", help="compute tangents and write glTF with TANGENT")
    t.add_argument("mesh", metavar="MESH", help=".gltf, .glb, .obj or .ply")
    t.add_argument("-o", "--output", required=True, metavar="OUT", help=".glb or .gltf")
    t.add_argument("--method", choices=("mikktspace", "lengyel"), default="mikktspace")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.add_argument("--force", action="store_true")
    t.set_defaults(func=cmd_tangents)

    i = sub.add_parser("info", help="what a mesh file holds")
    i.add_argument("mesh", metavar="MESH")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info)

    r = sub.add_parser("render", help="render a mesh file or a built-in scene with per-pixel normals")
    r.add_argument("scene", metavar="SCENE", help="a .gltf/.glb/.obj/.ply file, or rocks-sphere, brick-wall, "
                   "brick-wall-geometry, cube")
    r.add_argument("-o", "--output", required=True, help=".png (colour) or .npy/.exr (an AOV, float)")
    r.add_argument("--size", default="960x540", metavar="WxH")
    r.add_argument("--normal-map", metavar="MAP", help="use this normal map on every material")
    r.add_argument("--albedo", metavar="TEX", help="use this base-colour texture on every material")
    r.add_argument("--uv-scale", type=float, default=1.0, metavar="S",
                   help="repeat the textures S times (brick-wall: a wall S times longer, still 2 triangles)")
    r.add_argument("--camera", metavar="EYE:TARGET", help="EX,EY,EZ:TX,TY,TZ")
    lens = r.add_mutually_exclusive_group()
    lens.add_argument("--fov", type=float, metavar="DEG", help="vertical field of view (perspective)")
    lens.add_argument("--ortho", type=float, metavar="HALF_HEIGHT", help="orthographic: world units above and "
                      "below the target")
    r.add_argument("--light", action="append", metavar="dir:X,Y,Z|point:X,Y,Z[:I]",
                   help="a light (repeat for several); dir points toward the light")
    r.add_argument("--shading", choices=("normal-mapped", "flat", "vertex", "world-space"), default="normal-mapped")
    r.add_argument("--frame", choices=("mikktspace", "orthonormal"), default="mikktspace")
    r.add_argument("--aov", choices=("normal", "tangent", "bitangent", "uv", "normal-map"))
    r.add_argument("--samples", type=int, default=4, metavar="N", help="MSAA samples (colour only)")
    r.add_argument("--force", action="store_true")
    r.set_defaults(func=cmd_render)

    k = sub.add_parser("bake", help="bake a high-poly's normals into a low-poly's normal map")
    k.add_argument("--high", nargs="+", required=True, metavar="HIGH", help="high-poly mesh file(s)")
    k.add_argument("--low", required=True, metavar="LOW", help="low-poly mesh file (its UV set 0 is baked into)")
    k.add_argument("-o", "--output", required=True, help=".png/.tga/.tif, or .exr/.npy for float32")
    k.add_argument("--size", type=int, default=1024, metavar="N", help="texels on a side")
    k.add_argument("--extrusion", type=float, metavar="E", help="ray start above the surface (default 2%% of "
                   "the low-poly's bounding-box diagonal)")
    k.add_argument("--max-distance", type=float, metavar="D", help="how far below the surface rays reach "
                   "(default 4%% of the diagonal)")
    k.add_argument("--cage", metavar="CAGE", help="a mesh with the low-poly's topology; rays start on it")
    k.add_argument("--samples", type=int, default=1, metavar="N", help="jittered samples per texel")
    k.add_argument("--padding", type=int, default=16, metavar="PX", help="dilate islands by this many texels")
    k.add_argument("--y", choices=("opengl", "directx"), default="opengl")
    k.add_argument("--bits", type=int, choices=(8, 16), default=8)
    k.add_argument("--report", metavar="REPORT.json", help="write texels covered, misses, fall-backs, seconds")
    k.add_argument("--verify", action="store_true", help="measure the angular error as a renderer would show it")
    k.add_argument("--verify-points", type=int, default=1_000_000, metavar="N")
    k.add_argument("--force", action="store_true")
    k.set_defaults(func=cmd_bake)

    st = sub.add_parser("studio", help="live preview of normal-map generation in the browser")
    st.add_argument("image", nargs="?", help="an image to start with (rocks and bricks are built in)")
    st.add_argument("--host", default="127.0.0.1", help="address to listen on (default: this machine only)")
    st.add_argument("--port", type=int, default=8765)
    st.set_defaults(func=cmd_studio)

    d = sub.add_parser("demo", help="the lecture's figures, on built-in content")
    d.add_argument("-o", "--output", default="demo-out", help="folder (default demo-out)")
    d.add_argument("--size", type=int, default=512, help="texture size in texels")
    d.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None, *, stdout: IO[str] | None = None,
         stderr: IO[str] | None = None) -> int:
    """Run the CLI; returns the exit status instead of exiting (``sys.exit(main())`` does that)."""
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits on --help / usage errors
        return int(exc.code or 0)
    try:
        return int(args.func(args, out, err))
    except NormalkitError as exc:
        print(f"normalkit {args.command}: error: {exc}", file=err)
        return 2
    except FileExistsError as exc:
        print(f"normalkit {args.command}: error: {exc}", file=err)
        return 2


def entry() -> None:  # pragma: no cover - the console script
    """``normalkit`` console script: run :func:`main`, then leave without interpreter teardown.

    Every output is closed and renamed into place before ``main`` returns; what remains at exit is the
    teardown of llvmlite (numba's LLVM), which takes ~0.25 s and does nothing for us. So flush the
    streams and ``os._exit``.
    """
    import os

    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
