"""Commands on meshes: tangents, info, bake."""

from __future__ import annotations

from typing import IO, Any

from ..errors import NormalkitError
from ..ops import OPERATIONS
from ._common import add_options, dump_json, force_option, show
from .batching import add_batch_options


def cmd_tangents(args, out: IO[str], err: IO[str]) -> int:
    from ..batch.plan import expand_inputs, is_folder_output
    from .batching import run_folder

    op = OPERATIONS["tangents"]
    options: Any = op.options.from_namespace(args)
    paths = expand_inputs(args.meshes)
    if is_folder_output(args.output, paths):  # a batch: <stem><ext> in the folder
        ext = args.ext if args.ext.startswith(".") else f".{args.ext}"
        if ext.lower() not in (".glb", ".gltf"):
            raise NormalkitError(f"--ext {ext}: expected .glb or .gltf")
        return run_folder(args, paths, command="tangents", options=options, name="{stem}", suffix=ext, err=err)
    result = op.run({"input": str(paths[0])}, args.output, options, overwrite=args.force)
    if args.json:
        result.notes = []  # they are in the JSON object
    return show(result, out, err, as_json=args.json)


def cmd_info(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    info = OPERATIONS["info"].run({"input": args.mesh}, None).report
    if args.json:
        dump_json(info, out)
        return 0
    prims, mats, lights = info["primitives"], info["materials"], info["lights"]
    print(f"{args.mesh}: {len(prims)} primitive(s), {len(mats)} material(s), {info['images']} image(s)", file=out)
    for p in prims:
        print(f"  {p['name']}: {p['vertices']} vertices, {p['triangles']} triangles, {', '.join(p['attributes'])}, "
              f"material {p['material']}" + (f", tangents from TEXCOORD_{p['tangent_uv_set']}"
                                              if p["tangent_uv_set"] else ""), file=out)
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
              f"normal map image {nm['image']} scale {nm['scale']} uv set {nm['texcoord']}" +
              (f" (looks {nm['convention']['looks']}, confidence {nm['convention']['confidence']:.2f})"
               if nm.get("convention") else "")) +
              (", double-sided" if mt["double_sided"] else "") + ", " + ", ".join(extras), file=out)
    for lt in lights:
        print(f"  light {lt['name']!r}: {lt['type']}, intensity {lt['intensity']:g}", file=out)
    for ext, where in info["unsupported_extensions"].items():
        print(f"  not supported (drawn without it): {ext}, used by {', '.join(where)}", file=out)
    box = info["bounding_box"]
    print(f"  bounding box {np.round(box['min'], 4).tolist()} .. {np.round(box['max'], 4).tolist()}", file=out)
    return 0


def cmd_bake(args, out: IO[str], err: IO[str]) -> int:
    from ..bake.kinds import BAKE_MAPS  # the bake's kernels are compiled with the package: nothing to note

    op = OPERATIONS["bake"]
    options = op.options.from_namespace(args)
    also = {name: getattr(args, f"{name}_out") for name in BAKE_MAPS if getattr(args, f"{name}_out")}
    result = op.run({"high": args.high, "low": args.low, "cage": args.cage}, args.output, options,
                    overwrite=args.force, report=args.report, progress=err, also=also, verify_image=args.verify_image)
    return show(result, out, err)


def add_parsers(sub) -> None:
    t = sub.add_parser("tangents", help=OPERATIONS["tangents"].help,
                       epilog="examples:\n  normalkit tangents model.glb -o model_t.glb\n"
                              "  normalkit tangents scan.obj -o scan.gltf --method lengyel --json")
    t.add_argument("meshes", nargs="+", metavar="MESH",
                   help=".gltf, .glb, .fbx, .usd(a/c/z), .obj or .ply file(s) or glob pattern(s)")
    t.add_argument("-o", "--output", required=True, metavar="OUT",
                   help=".glb or .gltf, or USD (.usda/.usdc/.usdz); a folder (made if missing) when it ends with / "
                        "or for several inputs")
    t.add_argument("--ext", default=".glb", help="output suffix in batch mode")
    add_options(t, OPERATIONS["tangents"].options)
    t.add_argument("--json", action="store_true", help="print one JSON object")
    force_option(t, "replace an existing output file")
    add_batch_options(t)
    t.set_defaults(func=cmd_tangents)

    i = sub.add_parser("info", help=OPERATIONS["info"].help, epilog="example:\n  normalkit info model.glb --json")
    i.add_argument("mesh", metavar="MESH", help=".gltf, .glb, .fbx, .usd(a/c/z), .obj or .ply")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=cmd_info)

    k = sub.add_parser("bake", help=OPERATIONS["bake"].help,
                       epilog="examples:\n  normalkit bake --high sculpt.glb --low game.glb -o game_n.png "
                              "--size 2048 --verify\n"
                              "  normalkit bake --high sculpt.glb --low game.glb -o n.png --ao ao.png --curvature "
                              "c.png --height h.png   # one set of rays\n"
                              "  normalkit bake --high parts_high.glb --low parts_low.glb -o n.png --match-names")
    k.add_argument("--high", nargs="+", required=True, metavar="HIGH", help="high-poly mesh file(s)")
    k.add_argument("--low", required=True, metavar="LOW", help="low-poly mesh file (its UV set 0 is baked into)")
    k.add_argument("--cage", metavar="CAGE", help="a mesh with the low-poly's topology; rays start on it")
    k.add_argument("-o", "--output", required=True, help=".png/.tga/.tif, or .exr/.npy for float32")
    from ..bake.kinds import BAKE_MAPS

    g = k.add_argument_group("other maps from the same rays (each a file: .png/.tif, .exr/.npy for float32)")
    for name, what in BAKE_MAPS.items():  # outputs, as -o is: not options of the bake
        g.add_argument("--" + name.replace("_", "-"), dest=f"{name}_out", metavar="FILE", help=f"also write {what}")
    add_options(k, OPERATIONS["bake"].options)
    k.add_argument("--report", metavar="REPORT.json", help="write texels covered, misses, fall-backs, seconds")
    k.add_argument("--verify-image", metavar="FILE", help="write --verify's error per texel (implies --verify): "
                   "black 0 deg .. white 10 deg; .exr/.npy: degrees")
    force_option(k)
    k.set_defaults(func=cmd_bake)
