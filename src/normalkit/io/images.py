"""Reading and writing images and normal maps: the only module that opens image files.

Formats, chosen by suffix:

========  =====================================  ============================
suffix    read                                   write
========  =====================================  ============================
.png      8/16-bit grey, grey+alpha, RGB, RGBA    8/16-bit, zlib level 0-9, tEXt
.jpg      8-bit (colour or grey)                  --
.tga      8-bit (Pillow)                          8-bit (Pillow)
.tif      8/16-bit, float                         8/16-bit
.exr      half/float                              float32, header attribute
.npy      any numeric array                       any numeric array
========  =====================================  ============================

Every reader checks the size against a pixel limit before decoding and rejects NaN or inf in float
data; every error names the file. Every writer is atomic and refuses to replace an existing file
unless ``overwrite=True``. Normal maps are linear data: no colour management is ever applied.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..codec import decode, encode, flip_stored_green
from ..conventions import METADATA_KEY, GreenChannel, parse_green
from ..errors import NormalkitError
from ._atomic import atomic_path
from .png import encode_png, read_png_header

READ_SUFFIXES = (".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff", ".exr", ".npy", ".dds", ".ktx2")
WRITE_SUFFIXES = (".png", ".tga", ".tif", ".tiff", ".exr", ".npy", ".dds", ".ktx2")
#: block-compressed containers: written from normal vectors (write_normal_map), read back as decoded texels
COMPRESSED_SUFFIXES = (".dds", ".ktx2")
FLOAT_SUFFIXES = (".exr", ".npy")
#: The integer depths each integer format holds (the studio offers only these)
INTEGER_BITS = {".png": (8, 16), ".tif": (8, 16), ".tiff": (8, 16), ".tga": (8,)}


def default_max_pixels() -> int:
    """The pixel limit: ``NORMALKIT_MAX_PIXELS`` from the environment, else 2**28 (16384 x 16384)."""
    return int(os.environ.get("NORMALKIT_MAX_PIXELS", str(2**28)))


@dataclass
class Image:
    """Pixels as read from a file.

    ``pixels`` is (H, W) or (H, W, C) in the file's own type (uint8, uint16 or float32), channels in
    RGB(A) order, row 0 at the top; ``meta`` holds the text entries the file carried.
    """

    pixels: NDArray
    path: Path
    meta: dict[str, str] = field(default_factory=dict)

    @property
    def convention(self) -> GreenChannel | None:
        """The green convention stored in the file, if any (an unknown tag counts as none: see ``tag_problem``)."""
        value = self.meta.get(METADATA_KEY)
        try:
            return parse_green(value) if value else None
        except ValueError:
            return None

    @property
    def tag_problem(self) -> str | None:
        """A sentence about a convention tag that names no known convention, else None."""
        value = self.meta.get(METADATA_KEY)
        if value and self.convention is None:
            return f"its {METADATA_KEY} tag says {value[:40]!r}, which is not 'opengl' or 'directx'"
        return None


def _fail(path: Path, problem: str) -> NormalkitError:
    return NormalkitError(f"{path}: {problem}", file=str(path))


def _check_size(path: Path, width: int, height: int, max_pixels: int) -> None:
    if width <= 0 or height <= 0:
        raise _fail(path, f"image has no pixels ({width}x{height})")
    if width * height > max_pixels:
        raise _fail(path, f"{width}x{height} is {width * height} pixels, over the limit of {max_pixels} "
                    "(raise it with max_pixels= or NORMALKIT_MAX_PIXELS)")


def _check_finite(path: Path, a: NDArray) -> None:
    if np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise _fail(path, f"float data holds {bad} NaN or inf values")


def _read_cv2(path: Path, blob: bytes, max_pixels: int) -> tuple[NDArray, dict[str, str]]:

    meta: dict[str, str] = {}
    grey_alpha = False
    if path.suffix.lower() == ".png":
        try:
            width, height, color, meta = read_png_header(blob)
            grey_alpha = color == 4
        except ValueError as exc:
            raise _fail(path, str(exc)) from None
    else:
        from PIL import Image as PILImage

        PILImage.MAX_IMAGE_PIXELS = None  # our own limit applies
        try:
            with PILImage.open(path) as im:
                width, height = im.size
        except Exception as exc:  # Pillow raises many types for unreadable files
            raise _fail(path, f"not a readable image ({exc})") from None
    _check_size(path, width, height, max_pixels)
    a = _imdecode(blob, path)
    if grey_alpha and a.ndim == 3:  # OpenCV expands grey+alpha to BGRA
        a = np.ascontiguousarray(a[..., [0, 3]])
    return a, meta


def _imdecode(blob: bytes, path: Path | str) -> NDArray:
    """OpenCV's decoder, channels put in RGB(A) order in place (no second copy of a large image)."""
    import cv2

    try:
        a = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise _fail(Path(path), f"could not decode the image ({str(exc).strip().splitlines()[-1][:120]})") from None
    if a is None:
        raise _fail(Path(path), "could not decode the image (truncated or corrupt)")
    if a.ndim == 3 and a.shape[2] == 3:
        cv2.cvtColor(a, cv2.COLOR_BGR2RGB, dst=a)
    elif a.ndim == 3 and a.shape[2] == 4:
        cv2.cvtColor(a, cv2.COLOR_BGRA2RGBA, dst=a)
    return a


def image_size(blob: bytes, what: str) -> tuple[int, int]:
    """(width, height) from an encoded image's header, without decoding pixels."""
    if blob[:8] == b"\x89PNG\r\n\x1a\n":
        try:
            w, h, _, _ = read_png_header(blob)
        except ValueError as exc:
            raise NormalkitError(f"{what}: {exc}") from None
        return w, h
    import io

    from PIL import Image as PILImage

    PILImage.MAX_IMAGE_PIXELS = None  # our own limit applies
    try:
        with PILImage.open(io.BytesIO(blob)) as im:
            return im.size
    except Exception as exc:
        raise NormalkitError(f"{what}: not a readable image ({type(exc).__name__})") from None


def _read_tga(path: Path, max_pixels: int) -> NDArray:
    from PIL import Image as PILImage

    PILImage.MAX_IMAGE_PIXELS = None
    try:
        with PILImage.open(path) as im:
            width, height = im.size
            _check_size(path, width, height, max_pixels)
            im.load()
            return np.asarray(im)
    except NormalkitError:
        raise
    except Exception as exc:
        raise _fail(path, f"not a readable TGA image ({exc})") from None


def _read_exr(path: Path, max_pixels: int) -> tuple[NDArray, dict[str, str]]:
    import OpenEXR

    try:  # the header alone first: a file that claims too many pixels is refused before any is decoded
        header = OpenEXR.File(str(path), header_only=True).header()
        (x0, y0), (x1, y1) = (tuple(v) for v in header["dataWindow"])
    except Exception as exc:
        raise _fail(path, f"not a readable EXR file ({exc})") from None
    _check_size(path, int(x1 - x0 + 1), int(y1 - y0 + 1), max_pixels)
    try:  # OpenEXR raises ValueError, RuntimeError and others for damaged files
        f = OpenEXR.File(str(path), separate_channels=True)
        channels = {k.split(".")[-1].upper(): v.pixels for k, v in f.channels().items()}
    except Exception as exc:
        raise _fail(path, f"not a readable EXR file ({str(exc)[:200]})") from None
    if not channels or any(c is None or np.ndim(c) != 2 for c in channels.values()):
        raise _fail(path, "not a readable EXR file (no pixel data)")
    order = [c for c in ("R", "G", "B", "A") if c in channels]
    if not order:
        order = ["Y"] if "Y" in channels else sorted(channels)
    planes = [np.asarray(channels[c], dtype=np.float32) for c in order]
    a = planes[0] if len(planes) == 1 else np.stack(planes, axis=-1)
    meta = {k: v for k, v in header.items() if isinstance(v, str)}
    return a, meta


def _read_npy(path: Path, max_pixels: int) -> NDArray:
    """A numeric (H, W) or (H, W, 1-4) array; the header is checked against the file's size before reading."""
    fmt = np.lib.format
    try:
        with open(path, "rb") as fh:
            version = fmt.read_magic(fh)
            if version not in ((1, 0), (2, 0), (3, 0)):
                raise ValueError(f"unknown format version {version}")
            head = fh.read(2 if version == (1, 0) else 4)  # the header's length: not past the file's end
            if len(head) < len(b"xx") or int.from_bytes(head, "little") > path.stat().st_size:
                raise ValueError("its header is longer than the file")
            fh.seek(-len(head), 1)
            read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, fortran, dtype = read(fh)
            offset = fh.tell()
    except Exception as exc:
        raise _fail(path, f"not a readable .npy array ({str(exc)[:160]})") from None
    if dtype.kind not in "biuf" or dtype.itemsize > 8:
        raise _fail(path, f"expected numbers, the array holds {dtype}")
    if len(shape) not in (2, 3) or (len(shape) == 3 and not 1 <= shape[2] <= 4):
        raise _fail(path, f"expected an (H, W) or (H, W, 1-4) array, got shape {shape}")
    _check_size(path, shape[1], shape[0], max_pixels)
    need = int(np.prod(shape)) * dtype.itemsize
    if offset + need > path.stat().st_size:
        raise _fail(path, f"truncated: its header promises {need} bytes of data, the file has "
                          f"{path.stat().st_size - offset}")
    try:
        a = np.load(path, mmap_mode="r", allow_pickle=False)
        return np.array(a, dtype=a.dtype.newbyteorder("=") if a.dtype.byteorder not in "=|" else a.dtype)
    except Exception as exc:
        raise _fail(path, f"not a readable .npy array ({str(exc)[:160]})") from None


def convention_meta(y: str | GreenChannel) -> dict[str, str]:
    """The metadata entry that records a normal map's green convention in PNG and EXR files."""
    return {METADATA_KEY: parse_green(y).value}


def decode_image_bytes(data: bytes, *, what: str = "image", max_pixels: int | None = None) -> NDArray:
    """Decode an encoded PNG/JPEG (e.g. embedded in glTF) to (H, W, C) in RGB(A) order, its own dtype.

    The size in the header is checked against the pixel limit before any pixel is decoded."""
    if not data:
        raise NormalkitError(f"{what}: is empty (0 bytes)")
    width, height = image_size(data, what)
    _check_size(Path(what), width, height, default_max_pixels() if max_pixels is None else max_pixels)
    a = _imdecode(data, what)
    return a[..., None] if a.ndim == 2 else a


def read_image(path: str | os.PathLike, *, max_pixels: int | None = None) -> Image:
    """Read an image file into an :class:`Image` (pixels in the file's own dtype).

    Raises :class:`~normalkit.errors.NormalkitError` naming the file when it is missing, empty,
    truncated, not an image, larger than ``max_pixels`` or holds NaN/inf.
    """
    p = Path(path)
    limit = default_max_pixels() if max_pixels is None else max_pixels
    suffix = p.suffix.lower()
    if suffix not in READ_SUFFIXES:
        raise _fail(p, f"unsupported suffix {suffix!r}; expected one of {', '.join(READ_SUFFIXES)}")
    if not p.exists():
        raise _fail(p, "no such file")
    if not p.is_file():
        raise _fail(p, "not a regular file (a folder, device or pipe)")
    if p.stat().st_size == 0:
        raise _fail(p, "file is empty (0 bytes)")
    meta: dict[str, str] = {}
    if suffix == ".npy":
        a = _read_npy(p, limit)
    elif suffix == ".exr":
        a, meta = _read_exr(p, limit)
    elif suffix == ".tga":
        a = _read_tga(p, limit)
    elif suffix in COMPRESSED_SUFFIXES:
        from ..maps.compress import decode_level

        if suffix == ".dds":
            from .dds import read_dds

            fmt, levels = read_dds(p, max_pixels=limit)
        else:
            from .ktx2 import read_ktx2

            fmt, levels, meta = read_ktx2(p, max_pixels=limit)
        try:
            a = decode_level(levels[0].data, levels[0].width, levels[0].height, fmt)
        except NormalkitError as exc:
            raise _fail(p, str(exc)) from None
    else:
        a, meta = _read_cv2(p, p.read_bytes(), limit)
    _check_finite(p, a)
    return Image(pixels=a, path=p, meta=meta)


def write_image(
    path: str | os.PathLike,
    pixels: NDArray,
    *,
    compression: int = 1,
    meta: dict[str, str] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write ``pixels`` ((H, W) or (H, W, C), RGB(A) order) atomically; the suffix picks the format.

    PNG and TIFF take uint8 or uint16, TGA uint8, EXR float (written as float32), NPY anything.
    ``meta`` is stored as PNG tEXt chunks or EXR string attributes (other formats drop it).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in WRITE_SUFFIXES:
        raise _fail(p, f"cannot write suffix {suffix!r}; expected one of {', '.join(WRITE_SUFFIXES)}")
    a = np.asarray(pixels)
    if suffix in COMPRESSED_SUFFIXES:
        raise _fail(p, "a block-compressed file is written from normal vectors: use write_normal_map or "
                       "normalkit encode")
    if suffix in INTEGER_BITS and a.dtype not in (np.uint8, np.uint16):
        raise _fail(p, f"{suffix} needs uint8 or uint16 pixels, got {a.dtype}")
    if suffix in INTEGER_BITS and a.dtype.itemsize * 8 not in INTEGER_BITS[suffix]:
        raise _fail(p, f"{suffix[1:].upper()} holds {'/'.join(map(str, INTEGER_BITS[suffix]))} bits per channel; "
                       f"use .png or .tif for 16 bits")
    with atomic_path(p, overwrite=overwrite) as tmp:
        if suffix == ".png":
            tmp.write_bytes(encode_png(a, compression=compression, text=meta))
        elif suffix == ".npy":
            with open(tmp, "wb") as fh:
                np.save(fh, a)
        elif suffix == ".exr":
            import OpenEXR

            header: dict[str, object] = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
            header.update(meta or {})
            f = a.astype(np.float32)
            names = {1: ["Y"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}[1 if f.ndim == 2 else f.shape[2]]
            planes = [f] if f.ndim == 2 else [np.ascontiguousarray(f[..., i]) for i in range(f.shape[2])]
            OpenEXR.File(header, dict(zip(names, planes, strict=True))).write(str(tmp))
        elif suffix == ".tga":
            from PIL import Image as PILImage

            PILImage.fromarray(a).save(tmp, format="TGA")
        else:  # TIFF
            import cv2

            bgr = a[..., [2, 1, 0, 3][: a.shape[2]]] if a.ndim == 3 and a.shape[2] >= 3 else a
            if not cv2.imwrite(str(tmp), np.ascontiguousarray(bgr)):
                raise _fail(p, "OpenCV could not write the TIFF")
    return p


def write_compressed(path: str | os.PathLike, normals: NDArray, fmt: str, *, mips: bool, convention: str,
                     quality: str = "normal", measure: str = "none", toksvig: bool = False, overwrite: bool = False):
    """Block-compress Y+ ``normals`` into .dds or .ktx2 by the suffix, stored in ``convention`` (DirectX's green
    flipped as 8-bit texels, 255 - g, before the blocks are encoded); returns (path, per-level report)."""
    from ..maps.compress import compress

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in COMPRESSED_SUFFIXES:
        raise _fail(p, f"expected a {' or '.join(COMPRESSED_SUFFIXES)} file name")
    levels, report = compress(normals, fmt, mips=mips, quality=quality, measure=measure, toksvig=toksvig,
                              y=convention)
    if suffix == ".dds":
        from .dds import write_dds

        return write_dds(p, levels, fmt, overwrite=overwrite), report
    from .ktx2 import write_ktx2

    return write_ktx2(p, levels, fmt, convention=convention, overwrite=overwrite), report


class NormalRows:
    """A normal map read and not yet decoded: ``rows(a, b)`` decodes rows a..b into float32 (b - a, W, 3) Y+
    vectors, so a measure of a large map (``check``) holds one strip of floats at a time, not the whole map.
    ``pixels`` are the texels as stored and ``declared`` the file's convention tag (or None)."""

    def __init__(self, pixels: NDArray, path: Path, directx: bool, normalize: bool, declared):
        self.pixels, self.path, self.declared = pixels, path, declared
        self.shape = (*pixels.shape[:2], 3)
        self._directx, self._normalize = directx, normalize
        self._float = np.issubdtype(pixels.dtype, np.floating) and path.suffix.lower() in FLOAT_SUFFIXES

    def rows(self, a: int = 0, b: int | None = None) -> NDArray:
        t = self.pixels[a:b]
        if self._float:
            from ..codec import reconstruct_z, renormalize

            v = t[..., :3].astype(np.float32)
            n = reconstruct_z(v) if t.shape[2] == 2 else (renormalize(v) if self._normalize else v)
            if self._directx:
                n[..., 1] *= -1.0
            return n
        try:  # integer texels: flipped where they are integers (max - g), the exact inverse of the writer
            return decode(flip_stored_green(t) if self._directx else t, normalize=self._normalize)
        except NormalkitError as exc:  # "texels: expected uint8, uint16 or float": which file's
            raise _fail(self.path, str(exc)) from None


def read_normal_rows(path: str | os.PathLike, *, y: str | GreenChannel | None = None, normalize: bool = True,
                     max_pixels: int | None = None) -> NormalRows:
    """The file of :func:`read_normal_map`, checked and read, its texels decoded only when asked for."""
    img = read_image(path, max_pixels=max_pixels)
    a = img.pixels
    if a.ndim != 3 or a.shape[2] not in (2, 3, 4):
        raise _fail(img.path, f"a normal map needs 2-4 channels, got shape {a.shape}")
    if y is None and img.tag_problem:
        raise _fail(img.path, f"{img.tag_problem}; say which it is (y= in Python, --from on the command line)")
    convention = parse_green(y) if y is not None else (img.convention or GreenChannel.OPENGL)
    return NormalRows(a, img.path, convention is GreenChannel.DIRECTX, normalize, img.convention)


def read_normal_map(
    path: str | os.PathLike,
    *,
    y: str | GreenChannel | None = None,
    normalize: bool = True,
    max_pixels: int | None = None,
) -> tuple[NDArray, GreenChannel | None]:
    """Read a normal map as float32 (H, W, 3) in [-1, 1] in normalkit's own Y+ convention.

    ``y`` says which convention the file uses; left as None, the file's stored tag is used, and a file
    without one is taken as OpenGL. Integer files are decoded (docs/conventions.md); float files (.exr, .npy)
    hold the vectors themselves. Returns the map and the convention the file declared (or None).
    """
    source = read_normal_rows(path, y=y, normalize=normalize, max_pixels=max_pixels)
    return source.rows(), source.declared


def write_normal_map(
    path: str | os.PathLike,
    normals: NDArray,
    *,
    bits: int = 8,
    y: str | GreenChannel = GreenChannel.OPENGL,
    compression: int = 1,
    dither: bool = False,
    overwrite: bool = False,
) -> Path:
    """Write a Y+ normal map ((H, W, 3) float in [-1, 1]) in convention ``y``, atomically.

    Integer formats (.png, .tga, .tif) are encoded with ``bits`` 8 or 16; float formats (.exr, .npy)
    store float32 vectors; .dds holds BC5 with the mip chain (``normalkit encode`` offers the other formats).
    The convention is recorded in PNG and EXR files (DDS has no place for it).
    """
    n = np.asarray(normals, dtype=np.float32)
    if n.ndim != 3 or n.shape[2] != 3:
        raise NormalkitError(f"normals: expected shape (H, W, 3), got {n.shape}")
    convention = parse_green(y)
    p = Path(path)
    meta = convention_meta(convention)
    if p.suffix.lower() in FLOAT_SUFFIXES and convention is GreenChannel.DIRECTX:
        n = flip_stored_green(n)  # floats: -y
    if p.suffix.lower() in COMPRESSED_SUFFIXES:  # BC5 with its mip chain, as engines load normal maps
        return write_compressed(p, n, "bc5", mips=True, convention=convention.value, overwrite=overwrite)[0]
    if p.suffix.lower() in FLOAT_SUFFIXES:
        return write_image(p, n, meta=meta, overwrite=overwrite)
    if bits not in (8, 16):
        raise NormalkitError(f"bits: expected 8 or 16, got {bits!r}", option="bits")
    if bits not in INTEGER_BITS.get(p.suffix.lower(), (bits,)):
        raise NormalkitError(f"{p}: TGA holds 8 bits per channel (bits={bits}); use .png or .tif", file=str(p))
    # integers: quantised as OpenGL, DirectX's green flipped in the integer domain (max - g: exact both ways)
    return write_image(p, encode(n, bits=bits, dither=dither, y=convention.value), compression=compression,
                       meta=meta, overwrite=overwrite)
