"""Operations on images and normal maps: generate, convert, check, blend, height, mips, encode.

Each takes its inputs, an output path and one frozen options dataclass, writes atomically, and returns a
:class:`~normalkit.ops.Result`; bad input raises :class:`~normalkit.errors.NormalkitError` naming the file or
option. Heavy modules are imported inside the functions, so declaring the options (the CLI's parsers, the studio's
schema) stays cheap.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import NormalkitError
from ..generate.options import DEFAULTS, GREEN, GenerateOptions
from ..options import Options, option
from ._files import check_output, naming, write_report
from ._result import Result, finite

PathLike = str | os.PathLike
BLEND_METHODS = ("rnm", "udn", "whiteout", "linear")
FORMATS = ("bc5", "bc7", "bc1", "rgba8", "rg8")
QUALITIES = ("fast", "normal", "best")
_FROM = "--from"


def _from(help_: str = "convention of the input (default: the file's tag, else opengl)") -> Any:
    return option(None, help_, choices=GREEN, flag=_FROM)


def _bits() -> Any:
    return option(8, "integer output depth", choices=(8, 16))


def _compression() -> Any:
    return option(1, "PNG deflate level (0 stores, 1 fast, 9 small)", lo=0, hi=9, metavar="LEVEL")


# ---------------------------------------------------------------- options
@dataclass(frozen=True)
class ConvertOptions(Options):
    """How ``convert`` rewrites a normal map."""

    operation = "convert"
    to: str | None = option(None, "convention written (default: the input's: --from, else its tag, else opengl)",
                            choices=GREEN)
    source_y: str | None = _from()
    renormalize: bool = option(False, "scale every texel to unit length")
    bits: int = _bits()
    compression: int = _compression()


@dataclass(frozen=True)
class CheckOptions(Options):
    """What ``check`` does with a map that is not valid."""

    operation = "check"
    strict: bool = option(False, "exit status 1 when a map is not valid (for scripts; a batch counts it failed)")


@dataclass(frozen=True)
class BlendOptions(Options):
    operation = "blend"
    method: str = option("rnm", "rnm: reoriented normal mapping; udn/whiteout: cheaper; linear: the naive average",
                         choices=BLEND_METHODS)
    y: str | None = option(None, "green convention written (default: the base map's)", choices=GREEN)
    bits: int = _bits()
    compression: int = _compression()


@dataclass(frozen=True)
class HeightOptions(Options):
    operation = "height"
    edges: str = option("wrap", "boundary of the integration", choices=("wrap", "mirror"))
    source_y: str | None = _from("convention of the input (default: its tag)")


@dataclass(frozen=True)
class MipsOptions(Options):
    operation = "mips"
    toksvig: bool = option(False, "also write Toksvig variance maps (16-bit)")
    source_y: str | None = _from("convention of the input (default: its tag)")
    bits: int = _bits()


@dataclass(frozen=True)
class EncodeOptions(Options):
    operation = "encode"
    format: str = option("bc5", "bc5: X and Y, Z rebuilt by the shader (desktop and consoles); bc7/bc1: RGB",
                         choices=FORMATS)
    mips: bool = option(False, "the renormalised mip chain too")
    toksvig: bool = option(False, "each level's Toksvig variance in alpha (rgba8, bc7)")
    quality: str = option("normal", "encoder effort", choices=QUALITIES)
    y: str | None = option(None, "green convention stored (default: the input's: --from, else its tag, else "
                           "opengl; KTX2 records it, DDS cannot)", choices=GREEN)
    source_y: str | None = _from("convention of the input (default: its tag)")


# ---------------------------------------------------------------- generate
def height_for(pixels: Any, options: GenerateOptions = DEFAULTS) -> Any:
    """The height field ``generate`` makes of ``pixels`` (grey is used as it is, without a float copy)."""
    from ..generate import height_from_image

    o = options
    grey = pixels.ndim == 2
    if grey and o.source == "alpha":
        raise NormalkitError("source alpha: this image has no alpha channel (it is grey)", option="source")
    if grey and not (o.invert or o.blur or o.dequantize or o.seamless):
        return pixels  # grey: the kernel reads uint8/uint16 directly, no float copy
    h = height_from_image(pixels, source=o.source, invert=o.invert, blur=o.blur, dequantize=o.dequantize,
                          edges=o.edges)
    if o.seamless:
        from ..generate.seamless import make_seamless

        h = make_seamless(h)
    return h


def tiling_note(name: str, ratio: float, options: GenerateOptions = DEFAULTS) -> str | None:
    """A note when the map is made to wrap (``--edges wrap``) from an image that does not tile (``ratio``: its
    :func:`~normalkit.tiling.seam_ratio`)."""
    from ..tiling import NOT_TILING

    if options.edges != "wrap" or options.seamless or ratio <= NOT_TILING:
        return None
    return (f"{name} does not tile (its opposite edges differ {ratio:.1f}x more than neighbouring texels), so "
            f"the wrapped map has a seam: --seamless makes it tile, --edges clamp treats its border as an edge")


def normals_for(height: Any, options: GenerateOptions = DEFAULTS, *, bits: int | None, y: str | None = None,
                out: Any = None) -> Any:
    """The normal map of ``height``: uint8/uint16 texels for ``bits`` 8/16, float32 vectors for None (into
    ``out`` when given). ``y`` overrides the convention (a writer that flips at the edge asks for opengl)."""
    from ..generate import normals_from_height

    o = options
    return normals_from_height(height, strength=o.strength, kernel=o.kernel, edges=o.edges, scales=o.weights,
                               min_z=o.min_z, y=y or o.y, bits=bits, dither=o.dither, out=out)


def _preload(bits: int | None) -> None:
    from ..generate import preload

    preload(bits=bits)


#: The maps ``generate`` can write beside the normal map (``also=``), by name: what each is, and its suffixes
SURFACE_MAPS = {
    "height": "the height the map is made from: 16-bit [0, 1] (.png/.tif), texel units (.exr/.npy)",
    "ao": "ambient occlusion of the same relief (horizon-based; --ao-radius, --ao-directions): 1 is open sky",
    "curvature": "convexity of the same relief: mid-grey flat, white a bump of --curvature-radius texels",
    "roughness": "a roughness estimate of the same relief (glTF's perceptual roughness: --roughness-base where "
                 "flat, rougher where it varies within --roughness-radius texels)",
}


def map_suffixes(name: str) -> tuple[str, ...]:
    """The suffixes ``generate`` writes the map ``name`` as ("normal" or one of :data:`SURFACE_MAPS`): block
    compression is for normal maps only, a height needs 16 bits or floats."""
    from ..io import COMPRESSED_SUFFIXES, WRITE_SUFFIXES

    if name == "normal":
        return WRITE_SUFFIXES
    if name == "height":
        return HEIGHT_SUFFIXES
    return tuple(x for x in WRITE_SUFFIXES if x not in COMPRESSED_SUFFIXES)


def extra_outputs(also: Mapping[str, PathLike] | None, dst: Path, overwrite: bool,
                  known: Mapping[str, str] = SURFACE_MAPS, what: str = "generate") -> dict[str, Path]:
    """The extra outputs of ``what``, checked before any work: known names, writable, none the same file as
    another."""
    out: dict[str, Path] = {}
    seen = {os.path.realpath(dst): "-o"}
    for name, path in (also or {}).items():
        if path in (None, ""):
            continue
        if name not in known:
            raise NormalkitError(f"{name}: not a map {what} writes; expected one of {', '.join(known)}",
                                 option=name)
        suffixes = map_suffixes(name)
        flag = "--" + name.replace("_", "-")  # an output, named as the command line spells it (as -o is)
        p = check_output(path, suffixes=suffixes, overwrite=overwrite, option=flag)
        real = os.path.realpath(p)
        if real in seen:
            raise NormalkitError(f"{flag} {p}: the same file as {seen[real]}", option=flag, file=str(p))
        seen[real] = flag
        out[name] = p
    return out


def _surface_pixels(name: str, suffix: str, unit_height: Any, options: GenerateOptions) -> tuple[Any, dict]:
    """One extra map's pixels for its file type, and the metadata that says how to read them."""
    import numpy as np

    from ..generate.surface import ambient_occlusion, curvature_map, roughness_map

    o = options
    floats = suffix in (".exr", ".npy")
    if name == "height":
        meta = {"normalkit:height": f"texel units = {o.strength:g} * value" if not floats else "texel units"}
        if floats:
            return (unit_height * np.float32(o.strength)).astype(np.float32), meta
        return np.round(np.clip(unit_height, 0, 1) * 65535).astype(np.uint16), meta
    if name == "ao":
        value = ambient_occlusion(unit_height, strength=o.strength, radius=o.ao_radius, directions=o.ao_directions,
                                  edges=o.edges)
        meta = {"normalkit:ao": f"radius {o.ao_radius} texels, {o.ao_directions} directions, 1 = open sky"}
    elif name == "roughness":
        value = roughness_map(unit_height, strength=o.strength, radius=o.roughness_radius, base=o.roughness_base,
                              edges=o.edges)
        meta = {"normalkit:roughness": f"perceptual roughness (alpha = value^2), base {o.roughness_base:g}, "
                                       f"normals averaged over sigma {o.roughness_radius:g} texels"}
    else:
        c = curvature_map(unit_height, strength=o.strength, radius=o.curvature_radius, blur=o.curvature_blur,
                          edges=o.edges)
        meta = {"normalkit:curvature": f"convexity * {o.curvature_radius:g} texels (smoothed {o.curvature_blur:g})"
                                       + ("" if floats else ", stored as 0.5 + 0.5 * clip(value, -1, 1)")}
        value = c if floats else 0.5 + 0.5 * np.clip(c, -1, 1)
    if floats:
        return value.astype(np.float32), meta
    top = 65535 if o.bits == 16 and suffix != ".tga" else 255
    return np.round(np.clip(value, 0, 1) * top).astype(np.uint16 if top > 255 else np.uint8), meta


def generate(input: PathLike, output: PathLike, options: GenerateOptions = DEFAULTS, *,  # noqa: A002
             overwrite: bool = False, also: Mapping[str, PathLike] | None = None) -> Result:
    """Make a tangent-space normal map of an image used as height and write it to ``output`` (the suffix picks
    the format: .png/.tga/.tif integers of ``options.bits``, .exr/.npy float, .dds/.ktx2 BC5 with mips).
    ``also`` writes maps of the same relief beside it (:data:`SURFACE_MAPS`: ``{"ao": "ao.png"}``); every
    output is checked before the work, and a failure leaves none of them.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from normalkit import write_image
    >>> from normalkit.ops import GenerateOptions, generate
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> src = write_image(folder / "flat.png", np.zeros((8, 8), np.uint8))
    >>> result = generate(src, folder / "flat_n.png", GenerateOptions(strength=12, y="directx"))
    >>> result.outputs == [folder / "flat_n.png"], result.summary.startswith("wrote")
    (True, True)
    >>> GenerateOptions(min_z=1.0)
    Traceback (most recent call last):
    ...
    normalkit.errors.NormalkitError: min_z: expected a number in [0, 1), got 1.0
    """
    options = GenerateOptions.of(options)  # the options, or a mapping of them by name
    import threading

    import numpy as np

    from ..io import COMPRESSED_SUFFIXES, FLOAT_SUFFIXES, WRITE_SUFFIXES, convention_meta, read_image, write_image

    dst = check_output(output, suffixes=WRITE_SUFFIXES, overwrite=overwrite)
    extra = extra_outputs(also, dst, overwrite)
    suffix = dst.suffix.lower()
    compressed = suffix in COMPRESSED_SUFFIXES  # encoded from the float vectors
    integer = suffix not in FLOAT_SUFFIXES and not compressed  # quantised in the same pass
    bits = options.bits if integer else None
    # import the kernels' modules while the image decodes (see generate.preload)
    loader = threading.Thread(target=_preload, args=(bits,), daemon=True)
    loader.start()
    image = read_image(input)
    loader.join()
    with naming(str(input)):
        note = None
        if options.edges == "wrap" and not options.seamless:  # the image's own seam, by check's rule
            from ..tiling import seam_ratio

            note = tiling_note(str(input), seam_ratio(image.pixels), options)
        height = height_for(image.pixels, options)
        del image  # a 16384² RGB image is 0.8 GB: free it before the normals are made
        normals = normals_for(height, options, bits=bits, y="opengl" if compressed else None)
        if extra:
            from ..generate.height import to_unit_float

            unit = to_unit_float(np.asarray(height))
            surfaces = {name: _surface_pixels(name, p.suffix.lower(), unit, options) for name, p in extra.items()}
            del unit
        del height
    written: list[Path] = []
    try:
        if compressed:  # the writer stores the convention (one flip, at the edge)
            from ..io import write_normal_map

            written.append(Path(write_normal_map(dst, normals, y=options.y, overwrite=overwrite)))
        else:
            written.append(Path(write_image(dst, normals, compression=options.compression,
                                            meta=convention_meta(options.y), overwrite=overwrite)))
        for name, p in extra.items():
            pixels, meta = surfaces[name]
            written.append(Path(write_image(p, pixels, compression=options.compression, meta=meta,
                                            overwrite=overwrite)))
    except BaseException:  # all of them or none (an interrupt included)
        for p in written:
            p.unlink(missing_ok=True)
        raise
    return Result(outputs=written, notes=[note] if note else [], summary="wrote " + ", ".join(map(str, written)))


# ---------------------------------------------------------------- convert, check, blend
def convert(input: PathLike, output: PathLike, options: ConvertOptions = ConvertOptions(), *,  # noqa: A002, B008
            overwrite: bool = False) -> Result:
    """Rewrite a normal map in another convention, depth or format. An untagged map whose data look DirectX
    while it is read as OpenGL gets a warning (``source_y`` says what it is)."""
    options = ConvertOptions.of(options)  # the options, or a mapping of them by name
    from ..io import WRITE_SUFFIXES, read_normal_map, write_normal_map

    dst = check_output(output, suffixes=WRITE_SUFFIXES, overwrite=overwrite)
    normals, declared = read_normal_map(input, y=options.source_y, normalize=options.renormalize)
    warnings = convention_warnings(normals, input, declared, options.source_y)
    to = options.to or source_convention(declared, options.source_y)  # a map keeps its convention unless asked
    path = write_normal_map(dst, normals, bits=options.bits, y=to, compression=options.compression,
                            overwrite=overwrite)
    return Result(outputs=[Path(path)], warnings=warnings, report={"convention": to},
                  summary=f"wrote {path} ({to}{'' if options.to else ', as the input'})")


#: At or above this detector confidence, data that look like the other convention get a warning
CONFIDENT = 0.8


def source_convention(declared: Any, given: str | None) -> str:
    """The convention a map is in: the one the user gave (``--from``), else the file's tag, else OpenGL."""
    return given or (declared.value if declared is not None else "opengl")


def convention_warnings(normals: Any, path: PathLike, declared: Any, given: str | None) -> list[str]:
    """The warning every reader of an untagged map gives when its data look DirectX but it is read as OpenGL."""
    if given is not None or declared is not None:
        return []
    from ..maps import detect_convention

    guess, confidence = detect_convention(normals)
    if guess == "directx" and confidence >= CONFIDENT:
        return [f"{path} has no convention tag and is read as OpenGL, but its data look DirectX "
                f"(confidence {confidence:.2f}); pass --from directx if it is"]
    return []


def check(input: PathLike, output: PathLike | None = None,  # noqa: A002
          options: CheckOptions = CheckOptions(), *, overwrite: bool = False) -> Result:  # noqa: B008
    """Measure a normal map as stored (no flip) and detect its convention; ``report`` is the JSON report, and
    ``output`` (a .json file) receives it. ``data`` is the :class:`~normalkit.maps.MapReport`. The map is read
    strip by strip (bounded memory at any size); ``report["hints"]`` says what a user can do about each finding,
    and ``report["tag_disagrees"]`` whether the file's convention tag and its data disagree."""
    options = CheckOptions.of(options)  # the options, or a mapping of them by name
    import json

    from ..io import read_normal_rows
    from ..maps import check_map

    dst = check_output(output, suffixes=(".json",), overwrite=overwrite) if output is not None else None
    src = read_normal_rows(input, y="opengl", normalize=False)  # as stored: no flip
    with naming(str(input)):
        found = check_map(src, stored=src.pixels)
    report = found.to_dict()
    declared = src.declared.value if src.declared else None
    report["declared"] = declared
    report["file"] = str(input)
    report["tag_disagrees"] = bool(declared and found.convention not in ("unknown", declared)
                                   and found.confidence >= CONFIDENT)
    report["hints"] = check_hints(report)
    outputs = []
    if dst is not None:
        from ..io._atomic import atomic_path

        with atomic_path(dst, overwrite=overwrite) as tmp:
            tmp.write_text(json.dumps(finite(report)) + "\n")
        outputs.append(dst)
    result = Result(outputs=outputs, report=report, data=found,
                    summary=f"{input}: " + ("valid" if report.get("valid") else "not valid"))
    if options.strict and not report.get("valid"):
        result.failed = _invalid(report)
    return result


def check_hints(report: dict) -> list[str]:
    """What a user can do about what ``check`` found (the same words in the table, the JSON and ``--strict``)."""
    f, hints = report["file"], []
    unit = report.get("unit_length") or {}
    z_bad = report.get("z_nonpositive_fraction", 0)
    if unit and not (unit["min"] > 0.97 and unit["max"] < 1.03):
        hints.append(("valid after" if not z_bad else "unit length after")
                     + f" `normalkit convert {f} -o OUT --renormalize` (8-bit and JPEG rounding change lengths; "
                     "shaders renormalise, so it renders the same)")
    if z_bad:
        hints.append("texels with z <= 0 point into the surface: a tangent-space map made too strong (lower "
                     "--strength), blended past the base, JPEG ringing at grazing texels, or an object-space map")
    if report.get("z_zero_rebuilt"):
        hints.append(f"{report['z_zero_rebuilt']:.3%} of texels have x² + y² >= 1 and z rebuilt as 0 (two "
                     "channels, as BC5 stores them): the encoder's rounding at grazing texels, not a fault")
    guess, conf, declared = report["convention"], report["confidence"], report.get("declared")
    if report.get("tag_disagrees"):
        hints.append(f"the file is tagged {declared} but its data look {guess} (confidence {conf:.2f}): if the "
                     f"data are {guess}, `normalkit convert {f} -o OUT --from {guess}` writes them tagged so")
    elif declared is None and guess == "directx" and conf >= CONFIDENT:
        hints.append(f"no convention tag, and the data look DirectX (confidence {conf:.2f}): commands read an "
                     "untagged map as OpenGL, so pass them --from directx")
    return hints


def _invalid(report: dict) -> str:
    why = []
    if report.get("z_nonpositive_fraction"):
        why.append(f"{report['z_nonpositive_fraction']:.3%} of texels have z <= 0")
    unit = report.get("unit_length") or {}
    if unit and (unit.get("min", 1) < 0.97 or unit.get("max", 1) > 1.03):
        why.append(f"lengths {unit.get('min', 0):.3f}..{unit.get('max', 0):.3f} (not unit within 3 %)")
    hints = report.get("hints") or []
    return (f"{report['file']}: not a valid normal map" + (f" ({'; '.join(why)})" if why else "")
            + (f"; {hints[0]}" if hints else ""))


def blend(base: PathLike, detail: PathLike, output: PathLike, options: BlendOptions = BlendOptions(), *,  # noqa: B008
          overwrite: bool = False) -> Result:
    """Blend a detail normal map onto a base one."""
    options = BlendOptions.of(options)  # the options, or a mapping of them by name
    from ..io import WRITE_SUFFIXES, read_normal_map, write_normal_map
    from ..maps import blend as blend_maps
    from ..maps import check_map

    dst = check_output(output, suffixes=WRITE_SUFFIXES, overwrite=overwrite)
    a, declared = read_normal_map(base)
    b, _ = read_normal_map(detail)
    y = options.y or source_convention(declared, None)
    with naming(str(detail)):
        both = blend_maps(a, b, method=options.method)
    notes = []
    report = check_map(both)
    if report.z_nonpositive_fraction > 0:
        notes.append(f"{report.z_nonpositive_fraction:.2%} of the blended texels point into the surface (z <= 0): "
                     f"the detail is too strong for the base there; `normalkit check` will call the map invalid")
    path = write_normal_map(dst, both, bits=options.bits, y=y, compression=options.compression,
                            overwrite=overwrite)
    return Result(outputs=[Path(path)], notes=notes, summary=f"wrote {path} ({options.method})")


# ---------------------------------------------------------------- height, mips, encode
HEIGHT_SUFFIXES = (".png", ".tif", ".tiff", ".exr", ".npy")


def height(input: PathLike, output: PathLike, options: HeightOptions = HeightOptions(), *,  # noqa: A002, B008
           overwrite: bool = False) -> Result:
    """Integrate a normal map into a height map: 16-bit [0, 1] (.png/.tif) or texel units (.exr/.npy)."""
    options = HeightOptions.of(options)  # the options, or a mapping of them by name
    import numpy as np

    from ..io import read_normal_map, write_image
    from ..maps import height_from_normals, normalize_height

    dst = check_output(output, suffixes=HEIGHT_SUFFIXES, overwrite=overwrite)
    normals, _ = read_normal_map(input, y=options.source_y)
    with naming(str(input)):
        result = height_from_normals(normals, edges=options.edges)
    unit, span = normalize_height(result.height)
    if dst.suffix.lower() in (".exr", ".npy"):
        path = write_image(dst, result.height, overwrite=overwrite)
    else:
        path = write_image(dst, np.round(unit * 65535).astype(np.uint16), overwrite=overwrite)
    return Result(outputs=[Path(path)], report={"span": span, "error_deg": result.error_deg},
                  summary=f"wrote {path}: height range {span:.4g} texel units (use --strength {span:.4g} on the "
                          f"[0, 1] image); round-trip error {result.error_deg:.3f} deg mean")


def mips(input: PathLike, output: PathLike, options: MipsOptions = MipsOptions(), *,  # noqa: A002, B008
         overwrite: bool = False) -> Result:
    """Write the renormalised mip chain of a normal map into the folder ``output`` (all levels or none)."""
    options = MipsOptions.of(options)  # the options, or a mapping of them by name
    import numpy as np

    from ..io import read_normal_map, write_image, write_normal_map
    from ..io._atomic import check_writable
    from ..maps import mip_chain

    folder = Path(output)
    if folder.exists() and not folder.is_dir():
        raise NormalkitError(f"output {folder}: exists and is not a folder", option="output", file=str(folder))
    normals, declared = read_normal_map(input, y=options.source_y)
    y = options.source_y or (declared.value if declared else "opengl")
    levels = mip_chain(normals, toksvig=options.toksvig)
    files: list[tuple[Path, Any, Any]] = []  # every file name first: nothing is written if one exists
    for i, level in enumerate(levels):
        h, w = level.normals.shape[:2]
        files.append((folder / f"mip{i:02d}_{w}x{h}.png", level.normals, None))
        if level.variance is not None:  # docs/conventions.md: sigma^2 clipped to [0, 1], 16 bits
            v16 = np.round(np.clip(level.variance, 0, 1) * 65535).astype(np.uint16)
            files.append((folder / f"toksvig{i:02d}_{w}x{h}.png", None, v16))
    if folder.is_dir():
        for path, _, _ in files:
            check_writable(path, overwrite=overwrite)
    made = [p for p in (folder, *folder.parents) if not p.exists()]  # the folders this makes, deepest first
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    try:
        for path, n, v in files:
            if n is not None:
                written.append(Path(write_normal_map(path, n, bits=options.bits, y=y, overwrite=overwrite)))
            else:
                written.append(Path(write_image(path, v, overwrite=overwrite)))
    except BaseException:  # all levels or none, and no folder of ours left empty (a full disk, a signal)
        for p in written:
            p.unlink(missing_ok=True)
        for d in made:
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    return Result(outputs=written, summary=f"wrote {len(levels)} levels to {folder}")


def encode(input: PathLike, output: PathLike, options: EncodeOptions = EncodeOptions(), *,  # noqa: A002, B008
           report: PathLike | None = None, measure: bool = False, overwrite: bool = False) -> Result:
    """Block-compress a normal map into DDS or KTX2, with the angular error each level costs (every level's
    when ``report`` (a .json file) is given or ``measure``)."""
    options = EncodeOptions.of(options)  # the options, or a mapping of them by name
    import time

    from ..io import COMPRESSED_SUFFIXES, read_normal_map
    from ..io.images import write_compressed
    from ..maps.compress import report_dict

    dst = check_output(output, suffixes=COMPRESSED_SUFFIXES, overwrite=overwrite)
    if report is not None:
        check_output(report, suffixes=(".json",), overwrite=overwrite, option="report")
    o = options
    normals, declared = read_normal_map(input, y=o.source_y)  # Y+; the writer stores y (KTX2 records it, DDS not)
    warnings = convention_warnings(normals, input, declared, o.source_y)
    y = o.y or source_convention(declared, o.source_y)  # a map keeps its convention unless asked
    t = time.perf_counter()
    with naming(str(input)):
        _, levels = write_compressed(dst, normals, o.format, mips=o.mips, quality=o.quality, convention=y,
                                     measure="all" if (report is not None or measure) else "first",
                                     toksvig=o.toksvig, overwrite=overwrite)
    summary = {"file": str(dst), "source": str(input), "format": o.format, "quality": o.quality,
               "convention": y, "levels": report_dict(levels), "bytes": dst.stat().st_size,
               "seconds": round(time.perf_counter() - t, 3)}
    outputs = [dst]
    if report is not None:
        outputs.append(write_report(report, summary, dst, overwrite=overwrite, indent=1))
    top = levels[0]
    kept = "" if o.y else " (the input's)"
    line = (f"wrote {dst}: {o.format}, {len(levels)} level(s), {summary['bytes']} bytes, green {y}{kept}; level 0 "
            f"{top.width}x{top.height}: mean {top.mean_deg:.3f} deg, p99 {top.p99_deg:.3f}, max {top.max_deg:.2f} "
            f"({top.bits_per_texel} bits/texel, {top.encode_seconds:.2f} s)")
    return Result(outputs=outputs, report=summary, warnings=warnings, summary=line)
