"""Commands on images and normal maps: generate, convert, check, blend, height, mips."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import IO, Any

from ..errors import NormalkitError
from ..generate.options import DEFAULTS
from ._common import about, check_output, dump_json, note_compiling, number, whole
from .batching import add_batch_options

KERNEL_CHOICES = ("central", "sobel", "sobel5", "scharr", "prewitt")
SOURCE_CHOICES = ("luminance", "average", "max", "min", "r", "g", "b", "alpha")
GREEN = ("opengl", "directx")


# ---------------------------------------------------------------- jobs (one file in, one file out)
def _generate_job(src: Path, dst: Path, *, args: argparse.Namespace, warn: IO[str] | None = None) -> Path:
    import threading

    from ..io import COMPRESSED_SUFFIXES, FLOAT_SUFFIXES, convention_meta, read_image, write_image

    compressed = dst.suffix.lower() in COMPRESSED_SUFFIXES  # encoded from the float vectors
    integer = dst.suffix.lower() not in FLOAT_SUFFIXES and not compressed  # quantised in the same pass
    # load numba and the kernel while the image decodes (see generate.preload)
    loader = threading.Thread(target=_preload, args=(args.bits if integer else None,), daemon=True)
    loader.start()
    image = read_image(src)
    loader.join()
    with about(str(src)):
        height = height_for(image.pixels, args)
        del image  # a 16384² RGB image is 0.8 GB: free it before the normals are made
        result = normals_for(height, args, bits=args.bits if integer else None)
        del height
    if compressed:  # the kernel wrote the convention's sign already: flip back, the writer applies --y
        from ..io import write_normal_map

        if args.y == "directx":
            result[..., 1] *= -1
        return write_normal_map(dst, result, y=args.y, overwrite=args.force)
    return write_image(dst, result, compression=args.compression, meta=convention_meta(args.y),
                       overwrite=args.force)


def height_for(pixels, args: argparse.Namespace):
    """The height field ``normalkit generate`` makes of ``pixels`` for its options (a parsed namespace).
    With :func:`normals_for`, what the command computes; the studio calls both, so its maps are the command's."""
    from ..generate import height_from_image

    grey = pixels.ndim == 2
    if grey and args.source == "alpha":
        raise NormalkitError("--source alpha: this image has no alpha channel (it is grey)")
    if grey and not (args.invert or args.blur or args.dequantize):
        return pixels  # grey: the kernel reads uint8/uint16 directly, no float copy
    return height_from_image(pixels, source=args.source, invert=args.invert, blur=args.blur,
                             dequantize=args.dequantize, edges=args.edges)


def normals_for(height, args: argparse.Namespace, *, bits: int | None, out=None):
    """The normal map of ``height`` for the options of ``normalkit generate``: uint8/uint16 texels for ``bits``
    8/16, float32 vectors for None (into ``out`` when given: see normals_from_height)."""
    from ..generate import normals_from_height

    scales = args.detail or (_float_list(args.scales, "--scales") if args.scales else None)
    return normals_from_height(height, strength=args.strength, kernel=args.kernel, edges=args.edges,
                               scales=scales, min_z=args.min_z, y=args.y, bits=bits, dither=args.dither, out=out)


def _preload(bits: int | None) -> None:
    from ..generate import preload

    preload(bits=bits)


def _convert_job(src: Path, dst: Path, *, args: argparse.Namespace, warn: IO[str] | None = None) -> Path:
    from ..io import read_normal_map, write_normal_map

    normals, declared = read_normal_map(src, y=args.source_y, normalize=args.renormalize)
    if args.source_y is None and declared is None:
        from ..maps import detect_convention

        guess, confidence = detect_convention(normals)
        if guess == "directx" and confidence >= 0.8:
            print(f"warning: {src} has no convention tag and is read as OpenGL, but its data look DirectX "
                  f"(confidence {confidence:.2f}); pass --from directx if it is", file=warn or sys.stderr)
    return write_normal_map(dst, normals, bits=args.bits, y=args.to, compression=args.compression,
                            overwrite=args.force)


def _float_list(text: str, name: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise NormalkitError(f"{name}: expected comma-separated numbers, got {text!r}") from None


def _run_many(job, args, err: IO[str], *, command: str, name: str, kernels, suffixes=None) -> int:
    """One input to one file, or many inputs into the folder ``args.output`` (a batch: see cli/batching.py).

    The folder is made when missing; every output is checked before the first job runs."""
    from ..batch.plan import expand_inputs, is_folder_output
    from ..io import WRITE_SUFFIXES
    from .batching import run_folder

    suffixes = suffixes or WRITE_SUFFIXES
    paths = expand_inputs(args.inputs)
    if not is_folder_output(args.output, paths):
        note_compiling(err, *kernels())
        dst = check_output(args.output, suffixes=suffixes, force=args.force)
        job(paths[0], dst, args=args, warn=err)
        return 0
    suffix = args.ext if args.ext.startswith(".") else f".{args.ext}"
    if suffix.lower() not in suffixes:
        raise NormalkitError(f"--ext {suffix}: expected one of {', '.join(suffixes)}")
    return run_folder(args, paths, command=command, name=name, suffix=suffix, err=err)


def _generate_kernels():
    from .._quantize import encode_kernel
    from ..generate._kernels import gradient_kernel, normals_kernel

    return normals_kernel, gradient_kernel, encode_kernel


def _convert_kernels():
    from .._quantize import encode_kernel

    return (encode_kernel,)


# ---------------------------------------------------------------- subcommands
def cmd_generate(args, out: IO[str], err: IO[str]) -> int:
    return _run_many(_generate_job, args, err, command="generate", name="{stem}_normal", kernels=_generate_kernels)


def cmd_convert(args, out: IO[str], err: IO[str]) -> int:
    return _run_many(_convert_job, args, err, command="convert", name="{stem}", kernels=_convert_kernels)


def cmd_check(args, out: IO[str], err: IO[str]) -> int:
    from ..batch.plan import expand_inputs
    from .batching import run_folder

    if args.output is not None:  # a report per map, <stem>.json in the folder, as a batch
        return run_folder(args, expand_inputs(args.maps), command="check", name="{stem}", suffix=".json", err=err)
    paths = expand_inputs(args.maps)
    if len(paths) > 1:
        raise NormalkitError("-o: several maps need -o FOLDER for their reports")
    _check_one(str(paths[0]), args.json, out)
    return 0


def _check_one(path: str, as_json: bool, out: IO[str]) -> None:
    from ..io import read_normal_map
    from ..maps import check_map

    raw, declared = read_normal_map(path, y="opengl", normalize=False)  # as stored: no flip
    with about(path):
        report = check_map(raw).to_dict()
    report["declared"] = declared.value if declared else None
    report["file"] = path
    if as_json:
        dump_json(report, out)
    else:
        for key, value in report.items():
            print(f"{key:>24}: {value}", file=out)


def cmd_blend(args, out: IO[str], err: IO[str]) -> int:
    from ..io import WRITE_SUFFIXES, read_normal_map, write_normal_map
    from ..maps import blend, check_map

    dst = check_output(args.output, suffixes=WRITE_SUFFIXES, force=args.force)
    base, _ = read_normal_map(args.base)
    detail, _ = read_normal_map(args.detail)
    with about(args.detail):
        both = blend(base, detail, method=args.method)
    report = check_map(both)
    if report.z_nonpositive_fraction > 0:
        print(f"note: {report.z_nonpositive_fraction:.2%} of the blended texels point into the surface (z <= 0): "
              f"the detail is too strong for the base there; `normalkit check` will call the map invalid",
              file=err)
    write_normal_map(dst, both, bits=args.bits, y=args.y, compression=args.compression, overwrite=args.force)
    return 0


def cmd_height(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from ..io import read_normal_map, write_image
    from ..maps import height_from_normals, normalize_height

    dst = check_output(args.output, suffixes=(".png", ".tif", ".tiff", ".exr", ".npy"), force=args.force)
    normals, _ = read_normal_map(args.map, y=args.source_y)
    with about(args.map):
        result = height_from_normals(normals, edges=args.edges)
    height, span = normalize_height(result.height)
    if dst.suffix.lower() in (".exr", ".npy"):
        write_image(dst, result.height, overwrite=args.force)
    else:
        write_image(dst, np.round(height * 65535).astype(np.uint16), overwrite=args.force)
    print(f"height range {span:.4g} texel units (use --strength {span:.4g} on the [0, 1] image); "
          f"round-trip error {result.error_deg:.3f} deg mean", file=out)
    return 0


def cmd_mips(args, out: IO[str], err: IO[str]) -> int:
    import numpy as np

    from ..io import read_normal_map, write_image, write_normal_map
    from ..io._atomic import check_writable
    from ..maps import mip_chain

    folder = Path(args.output)
    if folder.exists() and not folder.is_dir():
        raise NormalkitError(f"-o {folder}: exists and is not a folder")
    normals, declared = read_normal_map(args.map, y=args.source_y)
    y = args.source_y or (declared.value if declared else "opengl")
    levels = mip_chain(normals, toksvig=args.toksvig)
    # every file name first: nothing is written if any of them exists without --force
    files: list[tuple[Path, Any, Any]] = []
    for i, level in enumerate(levels):
        h, w = level.normals.shape[:2]
        files.append((folder / f"mip{i:02d}_{w}x{h}.png", level.normals, None))
        if level.variance is not None:  # docs/conventions.md: sigma^2 clipped to [0, 1], 16 bits
            v16 = np.round(np.clip(level.variance, 0, 1) * 65535).astype(np.uint16)
            files.append((folder / f"toksvig{i:02d}_{w}x{h}.png", None, v16))
    if folder.is_dir():
        for path, _, _ in files:
            check_writable(path, overwrite=args.force)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    try:
        for path, n, v in files:
            if n is not None:
                written.append(write_normal_map(path, n, bits=args.bits, y=y, overwrite=args.force))
            else:
                written.append(write_image(path, v, overwrite=args.force))
    except BaseException:  # all levels or none
        for p in written:
            p.unlink(missing_ok=True)
        raise
    print(f"wrote {len(levels)} levels to {folder}", file=out)
    return 0


def cmd_encode(args, out: IO[str], err: IO[str]) -> int:
    """Block-compress normal maps into DDS, with the angular error each mip level costs."""
    import time

    from ..batch.plan import expand_inputs
    from ..io import COMPRESSED_SUFFIXES, read_normal_map
    from ..io.images import write_compressed
    from ..maps.compress import report_dict

    dst = check_output(args.output, suffixes=COMPRESSED_SUFFIXES, force=args.force)
    if args.report:
        check_output(args.report, suffixes=(".json",), force=args.force, what="--report")
    paths = expand_inputs(args.maps)
    if len(paths) != 1:
        raise NormalkitError("MAP: one map to one file (a batch: normalkit convert 'maps/*.png' -o out/ --ext .dds)")
    normals, declared = read_normal_map(paths[0], y=args.source_y)
    y = args.y
    if y == "directx":  # stored as the convention asks; KTX2 records it, DDS cannot (the report says it)
        normals = normals.copy()
        normals[..., 1] *= -1
    t = time.perf_counter()
    with about(str(paths[0])):
        _, report = write_compressed(dst, normals, args.format, mips=args.mips, quality=args.quality, convention=y,
                                     measure="all" if (args.report or args.json) else "first", toksvig=args.toksvig,
                                     overwrite=args.force)
    summary = {"file": str(dst), "source": str(paths[0]), "format": args.format, "quality": args.quality,
               "convention": y, "levels": report_dict(report), "bytes": dst.stat().st_size,
               "seconds": round(time.perf_counter() - t, 3)}
    if args.report:
        from ..io._atomic import atomic_path

        with atomic_path(args.report, overwrite=args.force) as tmp:
            tmp.write_text(json.dumps(summary, indent=1))
    if args.json:
        dump_json(summary, out)
    else:
        top = report[0]
        print(f"{dst}: {args.format}, {len(report)} level(s), {summary['bytes']} bytes, green {y}; level 0 "
              f"{top.width}x{top.height}: mean {top.mean_deg:.3f} deg, p99 {top.p99_deg:.3f}, max {top.max_deg:.2f} "
              f"({top.bits_per_texel} bits/texel, {top.encode_seconds:.2f} s)", file=out)
    return 0


# ---------------------------------------------------------------- parsers
def _output_options(p: argparse.ArgumentParser, *, y_help: str) -> None:
    p.add_argument("--y", choices=GREEN, default=DEFAULTS.y, help=y_help)
    p.add_argument("--bits", type=int, choices=(8, 16), default=DEFAULTS.bits, help="integer output depth")
    p.add_argument("--compression", type=whole(lo=0, hi=9), default=DEFAULTS.compression, metavar="LEVEL",
                   help="PNG deflate level 0-9 (0 stores, 1 fast, 9 small)")
    p.add_argument("--force", action="store_true", help="replace existing output files")


GENERATE_EXAMPLES = """examples:
  normalkit generate rocks_height.png -o rocks_n.png
  normalkit generate photo.jpg -o photo_n.png --strength 12 --blur 1 --detail medium
  normalkit generate 'textures/*.png' -o out/     # a batch: the folder is made, names are <stem>_normal.png
"""


def add_parsers(sub) -> None:
    g = sub.add_parser("generate", help="normal map from a colour or height image", epilog=GENERATE_EXAMPLES,
                       description="Make a tangent-space normal map from an image used as height.")
    g.add_argument("inputs", nargs="+", metavar="INPUT", help="image file(s) or glob pattern(s)")
    g.add_argument("-o", "--output", required=True,
                   help="output file; a folder (made if missing) when it ends with / or for several inputs")
    g.add_argument("--strength", type=number(), default=DEFAULTS.strength,
                   help="k: n ~ (-k dh/dx, -k dh/dy, 1), derivatives per texel (docs/conventions.md)")
    g.add_argument("--kernel", choices=KERNEL_CHOICES, default=DEFAULTS.kernel,
                   help="derivative kernel; all have unit gain on a ramp, so they differ in noise, not look")
    g.add_argument("--blur", type=number(lo=0), default=DEFAULTS.blur, metavar="SIGMA",
                   help="Gaussian pre-blur sigma in texels (at most the image's size)")
    detail = g.add_mutually_exclusive_group()
    detail.add_argument("--detail", choices=("none", "fine", "medium", "coarse", "all"),
                        help="detail preset: weights of bands blurred with sigma 0, 1, 2, 4, ...")
    detail.add_argument("--scales", metavar="W1,W2,...", help="weights of detail bands (sigma 0, 1, 2, 4, ...)")
    g.add_argument("--source", choices=SOURCE_CHOICES, default=DEFAULTS.source, help="how colour becomes height")
    g.add_argument("--invert", action="store_true", help="dark is high")
    g.add_argument("--dequantize", action="store_true", help="smooth away 8-bit terraces in the height")
    g.add_argument("--edges", choices=("wrap", "clamp"), default=DEFAULTS.edges,
                   help="wrap: tileable (seamless output); clamp: one-sided differences at the border")
    g.add_argument("--min-z", type=number(lo=0, hi=1, hi_open=True), default=DEFAULTS.min_z, metavar="Z",
                   help="limit slopes so that n.z >= Z")
    g.add_argument("--dither", action="store_true", help="dither 8-bit output (grain instead of banding)")
    g.add_argument("--ext", default=".png", help="output suffix in batch mode")
    _output_options(g, y_help="green convention written")
    add_batch_options(g)
    g.set_defaults(func=cmd_generate)

    c = sub.add_parser("check", help="measure a normal map and detect its green convention",
                       epilog="examples:\n  normalkit check rocks_n.png --json\n"
                              "  normalkit check 'maps/*.png' -o reports/     # reports/<stem>.json for each")
    c.add_argument("maps", nargs="+", metavar="MAP", help="normal map image (.png, .tga, .tif, .exr, .npy ...)")
    c.add_argument("-o", "--output", help="folder for one JSON report per map (a batch)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--force", action="store_true", help="replace existing reports")
    add_batch_options(c)
    c.set_defaults(func=cmd_check)

    v = sub.add_parser("convert", help="change convention, depth or format of a normal map",
                       epilog="examples:\n  normalkit convert n_dx.png -o n_gl.png --to opengl --from directx\n"
                              "  normalkit convert 'maps/*.png' -o gl/ --to opengl   # same names in gl/")
    v.add_argument("inputs", nargs="+", metavar="MAP", help="normal map file(s) or glob pattern(s)")
    v.add_argument("-o", "--output", required=True,
                   help="output file; a folder (made if missing) when it ends with / or for several inputs")
    v.add_argument("--to", choices=GREEN, default="opengl", help="convention written")
    v.add_argument("--from", dest="source_y", choices=GREEN,
                   help="convention of the input (default: the file's tag, else opengl)")
    v.add_argument("--renormalize", action="store_true", help="scale every texel to unit length")
    v.add_argument("--bits", type=int, choices=(8, 16), default=8, help="integer output depth")
    v.add_argument("--compression", type=whole(lo=0, hi=9), default=1, metavar="LEVEL", help="PNG deflate level")
    v.add_argument("--ext", default=".png", help="output suffix in batch mode")
    v.add_argument("--force", action="store_true", help="replace existing output files")
    add_batch_options(v)
    v.set_defaults(func=cmd_convert)

    b = sub.add_parser("blend", help="blend a detail normal map onto a base",
                       epilog="example:\n  normalkit blend base.png detail.png -o both.png --method rnm")
    b.add_argument("base", metavar="BASE", help="the base normal map")
    b.add_argument("detail", metavar="DETAIL", help="the detail normal map (same size)")
    b.add_argument("-o", "--output", required=True, help="output file")
    b.add_argument("--method", choices=("rnm", "udn", "whiteout", "linear"), default="rnm",
                   help="rnm: reoriented normal mapping; udn/whiteout: cheaper; linear: the naive average")
    _output_options(b, y_help="green convention written")
    b.set_defaults(func=cmd_blend)

    h = sub.add_parser("height", help="integrate a normal map into a height map",
                       epilog="example:\n  normalkit height rocks_n.png -o rocks_h.png")
    h.add_argument("map", metavar="MAP", help="normal map image")
    h.add_argument("-o", "--output", required=True, help=".png/.tif (16-bit, [0,1]) or .exr/.npy (texel units)")
    h.add_argument("--edges", choices=("wrap", "mirror"), default="wrap", help="boundary of the integration")
    h.add_argument("--from", dest="source_y", choices=GREEN, help="convention of the input (default: its tag)")
    h.add_argument("--force", action="store_true", help="replace an existing output file")
    h.set_defaults(func=cmd_height)

    e = sub.add_parser("encode", help="block-compress a normal map into DDS or KTX2 (BC5, BC7, BC1, RGBA8, RG8)",
                       epilog="examples:\n  normalkit encode rocks_n.png -o rocks_n.dds --format bc5 --mips\n"
                              "  normalkit encode rocks_n.png -o rocks_n.dds --format bc7 --quality best --json")
    e.add_argument("maps", nargs=1, metavar="MAP", help="normal map image")
    e.add_argument("-o", "--output", required=True, help=".dds, or .ktx2 (which also records the green convention)")
    e.add_argument("--format", choices=("bc5", "bc7", "bc1", "rgba8", "rg8"), default="bc5",
                   help="bc5: X and Y, Z rebuilt by the shader (desktop and consoles); bc7/bc1: RGB")
    e.add_argument("--mips", action="store_true", help="the renormalised mip chain too")
    e.add_argument("--toksvig", action="store_true", help="each level's Toksvig variance in alpha (rgba8, bc7)")
    e.add_argument("--quality", choices=("fast", "normal", "best"), default="normal", help="BC7 encoder effort")
    e.add_argument("--y", choices=GREEN, default="opengl", help="green convention stored (KTX2 records it, DDS cannot)")
    e.add_argument("--from", dest="source_y", choices=GREEN, help="convention of the input (default: its tag)")
    e.add_argument("--report", metavar="REPORT.json", help="per level: angular error (mean, p99, max), bits per "
                   "texel, encode seconds")
    e.add_argument("--json", action="store_true", help="print the report as one JSON object")
    e.add_argument("--force", action="store_true", help="replace existing files")
    e.set_defaults(func=cmd_encode)

    m = sub.add_parser("mips", help="write the mip chain of a normal map",
                       epilog="example:\n  normalkit mips rocks_n.png -o mips/ --toksvig")
    m.add_argument("map", metavar="MAP", help="normal map image")
    m.add_argument("-o", "--output", required=True, help="folder (made if missing)")
    m.add_argument("--toksvig", action="store_true", help="also write Toksvig variance maps (16-bit)")
    m.add_argument("--from", dest="source_y", choices=GREEN, help="convention of the input (default: its tag)")
    m.add_argument("--bits", type=int, choices=(8, 16), default=8, help="integer output depth")
    m.add_argument("--force", action="store_true", help="replace existing output files")
    m.set_defaults(func=cmd_mips)
