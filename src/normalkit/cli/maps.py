"""Commands on images and normal maps: generate, convert, check, blend, height, mips, encode."""

from __future__ import annotations

import argparse
from typing import IO, Any

from ..errors import NormalkitError
from ..ops import OPERATIONS
from ._common import add_options, dump_json, force_option, show
from .batching import add_batch_options


def run_many(command: str, args: argparse.Namespace, out: IO[str], err: IO[str], *, name: str,
             suffixes: tuple[str, ...] | None = None, **kwargs: Any) -> int:
    """One input to one file, or many inputs into the folder ``args.output`` (a batch: see cli/batching.py).

    The folder is made when the first job starts; every output is checked before the first job runs."""
    from ..batch.plan import expand_inputs, is_folder_output
    from ..io import WRITE_SUFFIXES
    from .batching import run_folder

    op = OPERATIONS[command]
    options = op.options.from_namespace(args)
    suffixes = suffixes or WRITE_SUFFIXES
    paths = expand_inputs(args.inputs)
    if not is_folder_output(args.output, paths):
        result = op.run({"input": str(paths[0])}, args.output, options, overwrite=args.force, **kwargs)
        return show(result, out, err, as_json=getattr(args, "json", False))
    suffix = args.ext if args.ext.startswith(".") else f".{args.ext}"
    if suffix.lower() not in suffixes:
        raise NormalkitError(f"--ext {suffix}: expected one of {', '.join(suffixes)}")
    return run_folder(args, paths, command=command, options=options, name=name, suffix=suffix, err=err)


# ---------------------------------------------------------------- subcommands
def cmd_generate(args, out: IO[str], err: IO[str]) -> int:
    from ..batch.plan import expand_inputs, is_folder_output
    from ..ops.maps import SURFACE_MAPS

    also = {name: getattr(args, f"{name}_out") for name in SURFACE_MAPS if getattr(args, f"{name}_out")}
    if also and is_folder_output(args.output, expand_inputs(args.inputs)):
        first = next(iter(also))
        raise NormalkitError(f"--{first}: names one file, so it goes with one input and -o FILE (not a folder batch)")
    extra: dict[str, Any] = {"also": also} if also else {}
    return run_many("generate", args, out, err, name="{stem}_normal", **extra)


def cmd_convert(args, out: IO[str], err: IO[str]) -> int:
    return run_many("convert", args, out, err, name="{stem}")


def cmd_check(args, out: IO[str], err: IO[str]) -> int:
    from ..batch.plan import expand_inputs
    from .batching import run_folder

    op = OPERATIONS["check"]
    options = op.options.from_namespace(args)
    paths = expand_inputs(args.maps)
    if args.output is not None:  # a report per map, <stem>.json in the folder, as a batch
        return run_folder(args, paths, command="check", options=options, name="{stem}", suffix=".json", err=err)
    results = [op.run({"input": str(p)}, None, options) for p in paths]  # every map read before one is printed
    if args.json:  # one map: its report; several: a list of them
        dump_json(results[0].report if len(results) == 1 else [r.report for r in results], out)
    else:
        print("\n\n".join(check_table(r.report) for r in results), file=out)
    failed = [r.failed for r in results if r.failed]
    for why in failed:
        print(f"normalkit check: {why}", file=err)
    return 1 if failed else 0


def check_table(r: dict) -> str:
    """A check's report as a person reads it: one line of verdict, then one line a measure, then what to do."""
    u = r["unit_length"]
    conv = r["convention"] if r["convention"] == "unknown" else f"{r['convention']} (confidence {r['confidence']:.2f})"
    lines = [f"{r['file']}: {'valid' if r['valid'] else 'NOT valid'} normal map",
             f"  {'convention':<16} {conv}; declared in the file: {r['declared'] or 'no'}"
             + ("  (the tag and the data disagree)" if r.get("tag_disagrees") else ""),
             f"  {'unit length':<16} mean {u['mean']:.4f}, min {u['min']:.4f}, max {u['max']:.4f}"
             + ("" if 0.97 <= u["min"] and u["max"] <= 1.03 else "  (not unit within 3 %)"),
             f"  {'z <= 0':<16} {r['z_nonpositive_fraction']:.3%} of texels"
             + ("  (pointing into the surface)" if r["z_nonpositive_fraction"] else "")
             + (f"; {r['z_zero_rebuilt']:.3%} rebuilt as z = 0 from two channels" if r.get("z_zero_rebuilt") else ""),
             f"  {'seams':<16} jump ratio {r['tileable']:.2f}: " + ("seamless" if r["seamless"] else "not tileable")]
    lines += [f"  hint: {h}" for h in r.get("hints") or ()]
    return "\n".join(lines)


def cmd_blend(args, out: IO[str], err: IO[str]) -> int:
    op = OPERATIONS["blend"]
    result = op.run({"base": args.base, "detail": args.detail}, args.output, op.options.from_namespace(args),
                    overwrite=args.force)
    return show(result, out, err)


def cmd_height(args, out: IO[str], err: IO[str]) -> int:
    op = OPERATIONS["height"]
    return show(op.run({"input": args.map}, args.output, op.options.from_namespace(args), overwrite=args.force),
                out, err)


def cmd_mips(args, out: IO[str], err: IO[str]) -> int:
    op = OPERATIONS["mips"]
    return show(op.run({"input": args.map}, args.output, op.options.from_namespace(args), overwrite=args.force),
                out, err)


def cmd_encode(args, out: IO[str], err: IO[str]) -> int:
    """Block-compress normal maps into DDS, with the angular error each mip level costs."""
    from ..batch.plan import expand_inputs

    paths = expand_inputs(args.maps)
    if len(paths) != 1:
        raise NormalkitError("MAP: one map to one file (a batch: normalkit convert 'maps/*.png' -o out/ --ext .dds)")
    op = OPERATIONS["encode"]
    result = op.run({"input": str(paths[0])}, args.output, op.options.from_namespace(args), overwrite=args.force,
                    report=args.report, measure=args.json)
    return show(result, out, err, as_json=args.json)


# ---------------------------------------------------------------- parsers
GENERATE_EXAMPLES = """examples:
  normalkit generate rocks_height.png -o rocks_n.png
  normalkit generate photo.jpg -o photo_n.png --strength 12 --blur 1 --detail medium
  normalkit generate photo.jpg -o n.png --height h.png --ao ao.png --curvature c.png   # the same relief
  normalkit generate 'textures/*.png' -o out/     # a batch: the folder is made, names are <stem>_normal.png
"""
FOLDER_OUTPUT = "output file; a folder (made if missing) when it ends with / or for several inputs"
CHECK_EPILOG = """exit status: 0 when the map was read and measured (valid or not: see "valid"); with --strict, 1 when
a map is not valid (unit length within 3 % and no texel with z <= 0); 2 when it cannot be read.

examples:
  normalkit check rocks_n.png --json
  normalkit check rocks_n.png --strict && echo ok
  normalkit check 'maps/*.png' -o reports/     # reports/<stem>.json for each"""


def add_parsers(sub) -> None:
    g = sub.add_parser("generate", help=OPERATIONS["generate"].help, epilog=GENERATE_EXAMPLES,
                       description="Make a tangent-space normal map from an image used as height.")
    g.add_argument("inputs", nargs="+", metavar="INPUT", help="image file(s) or glob pattern(s)")
    g.add_argument("-o", "--output", required=True, help=FOLDER_OUTPUT)
    add_options(g, OPERATIONS["generate"].options)
    from ..ops.maps import SURFACE_MAPS

    for name, what in SURFACE_MAPS.items():  # outputs, as -o is: not options of the map
        g.add_argument(f"--{name}", dest=f"{name}_out", metavar="FILE", help=f"also write {what}")
    g.add_argument("--ext", default=".png", help="output suffix in batch mode")
    force_option(g)
    add_batch_options(g)
    g.set_defaults(func=cmd_generate)

    c = sub.add_parser("check", help=OPERATIONS["check"].help, epilog=CHECK_EPILOG)
    c.add_argument("maps", nargs="+", metavar="MAP", help="normal map image (.png, .tga, .tif, .exr, .npy ...)")
    c.add_argument("-o", "--output", help="folder for one JSON report per map (a batch)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    add_options(c, OPERATIONS["check"].options)
    force_option(c, "replace existing reports")
    add_batch_options(c)
    c.set_defaults(func=cmd_check)

    v = sub.add_parser("convert", help=OPERATIONS["convert"].help,
                       epilog="examples:\n  normalkit convert n_dx.png -o n_gl.png --to opengl --from directx\n"
                              "  normalkit convert 'maps/*.png' -o gl/ --to opengl   # same names in gl/")
    v.add_argument("inputs", nargs="+", metavar="MAP", help="normal map file(s) or glob pattern(s)")
    v.add_argument("-o", "--output", required=True, help=FOLDER_OUTPUT)
    add_options(v, OPERATIONS["convert"].options)
    v.add_argument("--ext", default=".png", help="output suffix in batch mode")
    force_option(v)
    add_batch_options(v)
    v.set_defaults(func=cmd_convert)

    b = sub.add_parser("blend", help=OPERATIONS["blend"].help,
                       epilog="example:\n  normalkit blend base.png detail.png -o both.png --method rnm")
    b.add_argument("base", metavar="BASE", help="the base normal map")
    b.add_argument("detail", metavar="DETAIL", help="the detail normal map (same size)")
    b.add_argument("-o", "--output", required=True, help="output file")
    add_options(b, OPERATIONS["blend"].options)
    force_option(b)
    b.set_defaults(func=cmd_blend)

    h = sub.add_parser("height", help=OPERATIONS["height"].help,
                       epilog="example:\n  normalkit height rocks_n.png -o rocks_h.png")
    h.add_argument("map", metavar="MAP", help="normal map image")
    h.add_argument("-o", "--output", required=True, help=".png/.tif (16-bit, [0,1]) or .exr/.npy (texel units)")
    add_options(h, OPERATIONS["height"].options)
    force_option(h, "replace an existing output file")
    h.set_defaults(func=cmd_height)

    e = sub.add_parser("encode", help=OPERATIONS["encode"].help + " (BC5, BC7, BC1, RGBA8, RG8)",
                       epilog="examples:\n  normalkit encode rocks_n.png -o rocks_n.dds --format bc5 --mips\n"
                              "  normalkit encode rocks_n.png -o rocks_n.dds --format bc7 --quality best --json")
    e.add_argument("maps", nargs=1, metavar="MAP", help="normal map image")
    e.add_argument("-o", "--output", required=True, help=".dds, or .ktx2 (which also records the green convention)")
    add_options(e, OPERATIONS["encode"].options)
    e.add_argument("--report", metavar="REPORT.json", help="per level: angular error (mean, p99, max), bits per "
                   "texel, encode seconds")
    e.add_argument("--json", action="store_true", help="print the report as one JSON object")
    force_option(e, "replace existing files")
    e.set_defaults(func=cmd_encode)

    m = sub.add_parser("mips", help=OPERATIONS["mips"].help,
                       epilog="example:\n  normalkit mips rocks_n.png -o mips/ --toksvig")
    m.add_argument("map", metavar="MAP", help="normal map image")
    m.add_argument("-o", "--output", required=True, help="folder (made if missing)")
    add_options(m, OPERATIONS["mips"].options)
    force_option(m)
    m.set_defaults(func=cmd_mips)
