"""The studio's state, kept on the server: the images (from the command line, uploads, the built-in textures),
each with an id, a name and its file on disk, and the functions that turn options into maps.

Options arrive as query parameters named like the command's options (``strength``, ``min_z``, ``detail``...)
and are parsed by ``normalkit generate``'s own parser: one definition of names, defaults and valid values for
the CLI, the API and the page, and the "equivalent command" the page shows is that parser's input.
"""

from __future__ import annotations

import contextlib
import io
import re
import secrets
import shutil
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import NormalkitError

#: Query parameters that are options of ``normalkit generate`` (the rest are the page's own).
GENERATE_OPTIONS = ("strength", "kernel", "blur", "detail", "scales", "source", "invert", "dequantize", "edges",
                    "min_z", "dither", "y", "bits")
SWITCHES = ("invert", "dequantize", "dither")
FORMATS = {"png": ".png", "tga": ".tga", "tif": ".tif", "exr": ".exr"}
_height_lock = threading.Lock()


@dataclass
class Entry:
    id: str
    name: str  #: the file name as the user knows it (shown, and the stem of downloads)
    path: Path  #: the file as received: what the equivalent command reads
    pixels: np.ndarray
    heights: dict = field(default_factory=dict)  #: the last height made of it, by the options it depends on


def safe_name(name: str) -> str:
    """A file name made of [A-Za-z0-9._-] only (never a path, never a header's trouble)."""
    base = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(name.replace("\\", "/")).name).strip("._") or "image"
    return base[:80]


class Session:
    """Images by id, in the order they came; a token that the page sends with every upload."""

    def __init__(self, paths: list[str] | None = None, *, builtins: bool = True):
        from ..io import read_image

        self.token = secrets.token_urlsafe(24)
        self.folder = Path(tempfile.mkdtemp(prefix="normalkit-studio-"))
        self.images: dict[str, Entry] = {}
        self._lock = threading.Lock()
        self._counter = 0
        for p in paths or []:  # the command line's images first
            img = read_image(p)
            self._add(Path(p).name, Path(p), img.pixels)
        if builtins:
            from ..io import write_image
            from ..textures import bricks, rocks

            for name, (albedo, _) in (("rocks.png", rocks(512)), ("bricks.png", bricks(512))):
                path = write_image(self.folder / name, np.round(albedo * 255).astype(np.uint8), overwrite=True)
                self._add(name, path, read_image(path).pixels)

    def _add(self, name: str, path: Path, pixels: np.ndarray) -> Entry:
        with self._lock:
            self._counter += 1
            entry = Entry(f"i{self._counter}", name, path, pixels)
            self.images[entry.id] = entry
        return entry

    def add_upload(self, name: str, data: bytes) -> Entry:
        """Decode an upload with the CLI's readers and pixel limit; keep its bytes as the command's input."""
        from ..io import read_image

        name = safe_name(name)
        with self._lock:
            self._counter += 1
            folder = self.folder / f"u{self._counter}"
        folder.mkdir()
        path = folder / name
        path.write_bytes(data)
        try:
            pixels = read_image(path).pixels
        except NormalkitError as exc:
            shutil.rmtree(folder, ignore_errors=True)
            raise NormalkitError(str(exc).replace(str(path), name)) from None
        return self._add(name, path, pixels)

    def get(self, image_id: str) -> Entry:
        entry = self.images.get(image_id)
        if entry is None:
            raise NormalkitError(f"image: no image {image_id[:40]!r} (upload one first)")
        return entry

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


# ---------------------------------------------------------------- options, as the command has them
def command_words(query: dict[str, str]) -> list[str]:
    """The options of ``normalkit generate`` that the query sets, as command-line words."""
    words: list[str] = []
    for name in GENERATE_OPTIONS:
        value = query.get(name)
        if value is None or value == "":
            continue
        flag = "--" + name.replace("_", "-")
        if name in SWITCHES:
            if value not in ("0", "1", "true", "false"):
                raise NormalkitError(f"{name}: expected 0 or 1, got {value[:20]!r}")
            if value in ("1", "true"):
                words.append(flag)
        else:
            words += [flag, value]
    return words


def parse(query: dict[str, str]):
    """The namespace ``normalkit generate`` would get, or a NormalkitError naming the bad option."""
    from ..cli import command_parser

    words = command_words(query)
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            return command_parser("generate").parse_args(["in.png", "-o", "out.png", *words])
    except SystemExit:
        text = err.getvalue().strip().splitlines()
        raise NormalkitError(text[-1].split("error: ", 1)[-1] if text else "invalid options") from None


def command_line(entry: Entry, query: dict[str, str], fmt: str = "png") -> str:
    """The command that writes what the download holds."""
    import shlex

    out = f"{Path(entry.name).stem}_normal{FORMATS.get(fmt, '.png')}"
    return shlex.join(["normalkit", "generate", entry.name, "-o", out, *command_words(query)])


def normals(entry: Entry, query: dict[str, str], *, max_size: int | None = None, bits: int | None = 8,
            rgba: bool = False):
    """The map of an image for the query's options, as the command computes it. ``max_size`` gives a reduced
    preview (every k-th texel, slopes and blur scaled so it looks like the full map); None is full size.
    ``rgba`` gives (H, W, 4) with alpha 255, written by the kernel itself (what the page draws)."""
    from ..cli.maps import height_for, normals_for

    args = parse(query)
    pixels = entry.pixels
    step = 1
    if max_size and max(pixels.shape[:2]) > max_size:
        step = int(np.ceil(max(pixels.shape[:2]) / max_size))
        args.strength, args.blur = args.strength / step, args.blur / step
    key = (entry.id, step, args.source, args.invert, args.blur, args.dequantize, args.edges)
    height = entry.heights.get(key)
    if height is None:  # a slider that moves strength or the kernel reuses the height
        if step > 1:
            pixels = np.ascontiguousarray(pixels[::step, ::step])
        height = height_for(pixels, args)
        with _height_lock:
            entry.heights.clear()  # one height per image is kept: the one the sliders are working on
            entry.heights[key] = height
    out = None
    if rgba:
        out = np.empty(np.shape(height)[:2] + (4,), np.uint8 if bits == 8 else np.uint16)
        out[..., 3] = 255 if bits == 8 else 65535
    return normals_for(height, args, bits=bits, out=out), args


def download(entry: Entry, query: dict[str, str], fmt: str) -> tuple[bytes, str]:
    """(file bytes, file name): what ``normalkit generate`` writes for this image and these options, made by
    the command itself on the image's own file."""
    from ..cli import main

    if fmt not in FORMATS:
        raise NormalkitError(f"format: expected one of {', '.join(FORMATS)}, got {fmt[:20]!r}")
    parse(query)  # a bad option is a 400, not a failed command
    name = f"{Path(entry.name).stem}_normal{FORMATS[fmt]}"
    with tempfile.TemporaryDirectory(prefix="normalkit-dl-") as tmp:
        out = Path(tmp) / name
        err = io.StringIO()
        code = main(["generate", str(entry.path), "-o", str(out), *command_words(query)], stdout=io.StringIO(),
                    stderr=err)
        if code != 0:
            raise NormalkitError(err.getvalue().strip().split("error: ", 1)[-1].replace(str(entry.path), entry.name))
        return out.read_bytes(), name
