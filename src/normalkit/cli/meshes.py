"""Commands on meshes: tangents, info, bake."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import IO

from ..errors import NormalkitError
from ._common import about, check_output, dump_json, note_compiling, number, whole
from .batching import add_batch_options


def _tangent_kernels(method: str):
    if method == "lengyel":
        from ..tangents.lengyel import _lengyel_kernel

        return (_lengyel_kernel,)
    from ..tangents import _mikk_kernel as mk

    return tuple(getattr(mk, n) for n in dir(mk) if hasattr(getattr(mk, n), "_cache"))


def cmd_tangents(args, out: IO[str], err: IO[str]) -> int:
    from ..batch.plan import expand_inputs, is_folder_output
    from .batching import run_folder

    paths = expand_inputs(args.meshes)
    if is_folder_output(args.output, paths):  # a batch: <stem><ext> in the folder
        ext = args.ext if args.ext.startswith(".") else f".{args.ext}"
        if ext.lower() not in (".glb", ".gltf"):
            raise NormalkitError(f"--ext {ext}: expected .glb or .gltf")
        return run_folder(args, paths, command="tangents", name="{stem}", suffix=ext, err=err)
    args.mesh = str(paths[0])
    return _tangents_one(args, out, err)


def _tangents_one(args, out: IO[str], err: IO[str]) -> int:
    from ..io import load_scene, write_gltf
    from ..tangents import compute_tangents

    check_output(args.output, suffixes=(".glb", ".gltf"), force=args.force)
    t0 = time.perf_counter()
    scene = load_scene(args.mesh)
    note_compiling(err, *_tangent_kernels(args.method))
    done = {}
    totals = {"vertices_in": 0, "vertices_out": 0, "triangles": 0, "degenerate_triangles": 0,
              "negative_w_corners": 0}
    notes: list[str] = []
    for inst in scene.instances:  # each source primitive once, even if several nodes place it
        key = inst.source if inst.source != (-1, -1) else id(inst.mesh)
        if key not in done:
            with about(args.mesh):
                done[key], report = compute_tangents(inst.mesh, method=args.method)
            for k in totals:
                totals[k] += getattr(report, k)
            notes += [f"{inst.mesh.name}: {n}" for n in report.notes]
        inst.mesh = done[key]
    write_gltf(args.output, scene, overwrite=args.force)
    summary = {"method": args.method, **totals, "primitives": len(done), "seconds": round(time.perf_counter() - t0, 3),
               "notes": notes, "output": str(args.output)}
    if args.json:
        dump_json(summary, out)
    else:
        for n in notes:
            print(f"note: {n}", file=err)
        print(f"{args.output}: {totals['triangles']} triangles, {totals['vertices_in']} -> {totals['vertices_out']} "
              f"vertices, {totals['negative_w_corners']} corners with w = -1, {totals['degenerate_triangles']} "
              f"degenerate triangles ({args.method}, {summary['seconds']} s)", file=out)
    return 0


def cmd_info(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from ..io import load_scene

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
             "base_color_texture": None if mt.base_color_texture is None else mt.base_color_texture.image,
             "base_color": list(mt.base_color), "metallic": mt.metallic, "roughness": mt.roughness,
             "metallic_roughness_texture": _image_of(mt.metallic_roughness_texture),
             "occlusion_texture": _image_of(mt.occlusion_texture), "emissive": list(mt.emissive),
             "emissive_texture": _image_of(mt.emissive_texture), "emissive_strength": mt.emissive_strength,
             "alpha_mode": mt.alpha_mode, "unsupported": list(mt.unsupported)}
            for mt in scene.materials]
    lo, hi = scene.bounds()
    unsupported: dict = {}
    if scene.document is not None:
        from ..io.gltf import unsupported_features

        unsupported = unsupported_features(scene)
    lights = [{"name": lt.name, "type": lt.kind, "intensity": lt.intensity, "color": list(lt.color)}
              for lt in scene.lights]
    info = {"file": str(args.mesh), "primitives": prims, "materials": mats, "images": len(scene.images),
            "lights": lights, "unsupported_extensions": unsupported,
            "bounding_box": {"min": lo.tolist(), "max": hi.tolist()}}
    if args.json:
        dump_json(info, out)
        return 0
    print(f"{args.mesh}: {len(prims)} primitive(s), {len(mats)} material(s), {len(scene.images)} image(s)", file=out)
    for p in prims:
        print(f"  {p['name']}: {p['vertices']} vertices, {p['triangles']} triangles, {', '.join(p['attributes'])}, "
              f"material {p['material']}", file=out)
    for i, mt in enumerate(mats):
        nm = mt["normal_map"]
        extras = [f"metallic {mt['metallic']:g}", f"roughness {mt['roughness']:g}"]
        extras += [what for what, key in (("metallic-roughness map", "metallic_roughness_texture"),
                                          ("occlusion map", "occlusion_texture"), ("emissive map", "emissive_texture"))
                   if mt[key] is not None]
        if any(mt["emissive"]) and mt["emissive_texture"] is None:
            extras.append("emissive")
        if mt["alpha_mode"] != "OPAQUE":
            extras.append(f"alpha {mt['alpha_mode']}")
        print(f"  material {i} {mt['name']!r}: " + ("no normal map" if nm is None else
              f"normal map image {nm['image']} scale {nm['scale']} uv set {nm['texcoord']}") +
              (", double-sided" if mt["double_sided"] else "") + ", " + ", ".join(extras), file=out)
    for lt in lights:
        print(f"  light {lt['name']!r}: {lt['type']}, intensity {lt['intensity']:g}", file=out)
    for ext, where in unsupported.items():
        print(f"  not supported (drawn without it): {ext}, used by {', '.join(where)}", file=out)
    print(f"  bounding box {np.round(lo, 4).tolist()} .. {np.round(hi, 4).tolist()}", file=out)
    return 0


def _image_of(ref) -> int | None:
    return None if ref is None else ref.image


def _scene_mesh(path: str, what: str):
    """All primitives of a mesh file in world space, merged into one mesh (the UV set 0 they share)."""
    from ..io import load_scene
    from ..mesh import merge

    scene = load_scene(path)
    with about(path):
        meshes = [inst.mesh.transformed(inst.world) for inst in scene.instances]
        if len(meshes) == 1:
            return meshes[0]
        if len({(m.uv is None, m.normals is None) for m in meshes}) > 1:
            raise NormalkitError(f"the {what}'s primitives differ in their attributes; give them UVs and normals")
        if any((m.tangents is None) != (meshes[0].tangents is None) for m in meshes):
            meshes = [m.with_(tangents=None) for m in meshes]
        return merge(meshes, name=Path(path).stem)


def cmd_bake(args, out: IO[str], err: IO[str]) -> int:
    from ..bake import bake_normals, verify_bake
    from ..io import FLOAT_SUFFIXES, WRITE_SUFFIXES, write_normal_map
    from ..io._atomic import atomic_path

    dst = check_output(args.output, suffixes=WRITE_SUFFIXES, force=args.force)
    if dst.suffix.lower() == ".tga" and args.bits != 8:
        raise NormalkitError(f"-o {dst}: TGA holds 8 bits per channel; use .png or .tif with --bits 16")
    if args.report:
        check_output(args.report, suffixes=(".json",), force=args.force, what="--report")
    from ..bake._kernels import normal_at_kernel, surface_kernel, to_tangent_kernel

    note_compiling(err, surface_kernel, normal_at_kernel, to_tangent_kernel)
    t0 = time.perf_counter()
    low = _scene_mesh(args.low, "low-poly")
    highs = [_scene_mesh(h, "high-poly") for h in args.high]
    cage = _scene_mesh(args.cage, "cage") if args.cage else None
    load_s = time.perf_counter() - t0
    with about("bake"):
        result = bake_normals(highs, low, size=args.size, extrusion=args.extrusion, max_distance=args.max_distance,
                              cage=cage, samples=args.samples, padding=args.padding, progress=err)
    rep = result.report
    for note in rep.notes:
        print(f"note: {note}", file=err)
    summary = rep.to_dict()
    if args.verify:  # before anything is written: a failure here leaves nothing behind
        import numpy as np

        from ..codec import decode, encode

        if dst.suffix.lower() in FLOAT_SUFFIXES:
            shown = result.normals
        else:  # check what will be written: the quantised texels
            shown = decode(encode(result.normals, bits=args.bits), normalize=False)
        t = time.perf_counter()  # the low-poly and BVH the bake used: its tangents, no second BVH build
        v = verify_bake(np.asarray(shown), result.high, result.low, points=args.verify_points,
                        extrusion=rep.extrusion, max_distance=rep.max_distance, cage=cage)
        rep.seconds["verify"] = round(time.perf_counter() - t, 3)
        summary["verify"] = v.to_dict()
        print(f"verify ({v.points} points): mean {v.mean_deg:.4f} deg, p99 {v.p99_deg:.4f}, max {v.max_deg:.3f}; "
              f"near island borders ({v.border_points} points): mean {v.border_mean_deg:.4f}, "
              f"p99 {v.border_p99_deg:.4f}, max {v.border_max_deg:.3f}", file=out)
    t = time.perf_counter()
    write_normal_map(dst, result.normals, bits=args.bits, y=args.y, overwrite=args.force)
    rep.seconds["load"] = round(load_s, 3)
    rep.seconds["write"] = round(time.perf_counter() - t, 3)
    summary["seconds"] = rep.seconds
    if args.report:
        try:
            with atomic_path(args.report, overwrite=args.force) as tmp:
                tmp.write_text(json.dumps(summary, indent=2))
        except BaseException:  # the map and its report, or neither
            dst.unlink(missing_ok=True)
            raise
    fb = rep.fallbacks
    print(f"{dst}: {rep.size[0]}x{rep.size[1]}, {rep.texels_covered} texels covered, {rep.misses} misses, "
          f"{sum(fb.values())} fall-backs ({fb.get('outward', 0)} outward hits, {fb.get('nearest', 0)} nearest-point "
          f"fills), {sum(rep.seconds.values()):.2f} s", file=out)
    return 0


def add_parsers(sub) -> None:
    t = sub.add_parser("tangents", help="compute tangents and write glTF with TANGENT",
                       epilog="examples:\n  normalkit tangents model.glb -o model_t.glb\n"
                              "  normalkit tangents scan.obj -o scan.gltf --method lengyel --json")
    t.add_argument("meshes", nargs="+", metavar="MESH", help=".gltf, .glb, .obj or .ply file(s) or glob pattern(s)")
    t.add_argument("-o", "--output", required=True, metavar="OUT",
                   help=".glb or .gltf; a folder (made if missing) when it ends with / or for several inputs")
    t.add_argument("--ext", default=".glb", help="output suffix in batch mode")
    t.add_argument("--method", choices=("mikktspace", "lengyel"), default="mikktspace",
                   help="mikktspace: what Blender and glTF tools use; lengyel: the lecture's per-vertex sums")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.add_argument("--force", action="store_true", help="replace an existing output file")
    add_batch_options(t)
    t.set_defaults(func=cmd_tangents)

    i = sub.add_parser("info", help="what a mesh file holds", epilog="example:\n  normalkit info model.glb --json")
    i.add_argument("mesh", metavar="MESH", help=".gltf, .glb, .obj or .ply")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=cmd_info)

    k = sub.add_parser("bake", help="bake a high-poly's normals into a low-poly's normal map",
                       epilog="example:\n  normalkit bake --high sculpt.glb --low game.glb -o game_n.png "
                              "--size 2048 --verify")
    k.add_argument("--high", nargs="+", required=True, metavar="HIGH", help="high-poly mesh file(s)")
    k.add_argument("--low", required=True, metavar="LOW", help="low-poly mesh file (its UV set 0 is baked into)")
    k.add_argument("-o", "--output", required=True, help=".png/.tga/.tif, or .exr/.npy for float32")
    k.add_argument("--size", type=whole(lo=1, hi=16384), default=1024, metavar="N", help="texels on a side")
    k.add_argument("--extrusion", type=number(lo=0), metavar="E", help="ray start above the surface (default 2%% "
                   "of the low-poly's bounding-box diagonal)")
    k.add_argument("--max-distance", type=number(lo=0, lo_open=True), metavar="D",
                   help="how far below the surface rays reach (default 4%% of the diagonal)")
    k.add_argument("--cage", metavar="CAGE", help="a mesh with the low-poly's topology; rays start on it")
    k.add_argument("--samples", type=whole(lo=1, hi=64), default=1, metavar="N", help="jittered samples per texel")
    k.add_argument("--padding", type=whole(lo=0, hi=4096), default=16, metavar="PX",
                   help="dilate islands by this many texels")
    k.add_argument("--y", choices=("opengl", "directx"), default="opengl", help="green convention written")
    k.add_argument("--bits", type=int, choices=(8, 16), default=8, help="integer output depth")
    k.add_argument("--report", metavar="REPORT.json", help="write texels covered, misses, fall-backs, seconds")
    k.add_argument("--verify", action="store_true", help="measure the angular error as a renderer would show it")
    k.add_argument("--verify-points", type=whole(lo=1, hi=100_000_000), default=1_000_000, metavar="N",
                   help="random surface points for --verify")
    k.add_argument("--force", action="store_true", help="replace existing output files")
    k.set_defaults(func=cmd_bake)
