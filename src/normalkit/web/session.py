"""The studio's state, kept on the server: the images (from the command line, uploads, the built-in textures),
each with an id, a name and its file on disk, and the functions that turn options into maps.

Options arrive as :class:`~normalkit.generate.options.GenerateOptions` (the app validates the query with the
model made from its declarations); maps are made by :mod:`normalkit.ops`' own functions, and the "equivalent
command" the page shows is those options' command-line words.
"""

from __future__ import annotations

import re
import secrets
import shutil
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import NormalkitError
from ..generate.options import DEFAULTS, GenerateOptions
from ..generate.seamless import seam_ratio

#: The download formats (DDS and KTX2: BC5 with its mips, as the command writes them)
FORMATS = {"png": ".png", "tga": ".tga", "tif": ".tif", "exr": ".exr", "dds": ".dds", "ktx2": ".ktx2"}
#: The uploads kept: at most this many bytes of decoded pixels (and this many images); the oldest upload goes
#: first (the command line's and the built-in images stay).
UPLOAD_BUDGET_BYTES = 2 << 30
MAX_UPLOADS = 64
_height_lock = threading.Lock()


@dataclass
class Entry:
    id: str
    name: str  #: the file name as the user knows it (shown, and the stem of downloads)
    path: Path  #: the file as received: what the equivalent command reads
    pixels: np.ndarray
    heights: dict = field(default_factory=dict)  #: the last height made of it, by the options it depends on
    upload: bool = False  #: an upload (its folder is the session's, removed when it is dropped)
    digest: str = ""  #: an upload's SHA-256: the same file uploaded again is the same image
    seam: float = 1.0  #: how much more its opposite edges differ than neighbouring texels (> 3: it does not tile)


def safe_name(name: str) -> str:
    """A file name made of [A-Za-z0-9._-] only (never a path, never a header's trouble)."""
    base = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(name.replace("\\", "/")).name).strip("._") or "image"
    return base[:80]


class Session:
    """Images by id, in the order they came; a token that the page sends with every upload."""

    def __init__(self, paths: list[str] | None = None, *, builtins: bool = True, bake: str | None = None):
        from ..io import read_image

        self.bake = None  #: a bake's outputs to show (normalkit.web.bake.BakeView), from ``--bake REPORT.json``
        if bake is not None:
            from .bake import load_bake

            self.bake = load_bake(bake)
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

    def _add(self, name: str, path: Path, pixels: np.ndarray, *, upload: bool = False, digest: str = "") -> Entry:
        with self._lock:
            self._counter += 1
            entry = Entry(f"i{self._counter}", name, path, pixels, upload=upload, digest=digest,
                          seam=seam_ratio(pixels))
            self.images[entry.id] = entry
        if upload:
            self._evict()
        return entry

    def _evict(self) -> None:
        """Drop the oldest uploads while the uploads hold more than the budget (the newest always stays)."""
        while True:
            with self._lock:
                uploads = [e for e in self.images.values() if e.upload]
                used = sum(e.pixels.nbytes for e in uploads)
                if len(uploads) <= 1 or (used <= UPLOAD_BUDGET_BYTES and len(uploads) <= MAX_UPLOADS):
                    return
                oldest = uploads[0]
            self.discard(oldest)

    def discard(self, entry: Entry) -> None:
        """Forget an image; an upload's file (and anything made beside it) is removed."""
        with self._lock:
            self.images.pop(entry.id, None)
        if entry.upload:
            shutil.rmtree(entry.path.parent, ignore_errors=True)

    def add_upload(self, name: str, data: bytes, *, reuse: bool = True) -> Entry:
        """Decode an upload with the CLI's readers and pixel limit; keep its bytes as the command's input. The
        same file (name and bytes) uploaded again is the image already here (``reuse``), now the newest."""
        import hashlib

        from ..io import read_image

        name = safe_name(name)
        digest = hashlib.sha256(data).hexdigest()
        with self._lock:
            same = next((e for e in self.images.values() if reuse and e.upload and e.digest == digest
                         and e.name == name), None)
            if same is not None:
                self.images[same.id] = self.images.pop(same.id)  # the newest: the last to be evicted
                return same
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
        return self._add(name, path, pixels, upload=True, digest=digest)

    def get(self, image_id: str) -> Entry:
        entry = self.images.get(image_id)
        if entry is None:
            raise NormalkitError(f"image: no image {image_id[:40]!r} (upload one first)")
        return entry

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


# ---------------------------------------------------------------- maps, as the command makes them
#: What a download can hold: the normal map, or one of the maps ``generate`` writes beside it
MAPS = ("normal", "height", "ao", "curvature", "roughness")


def _names(entry: Entry, fmt: str, map_: str) -> tuple[str, str]:
    """(the normal map's file name, the downloaded file's name)."""
    if fmt not in FORMATS:
        raise NormalkitError(f"format: expected one of {', '.join(FORMATS)}, got {fmt[:20]!r}", option="format")
    if map_ not in MAPS:
        raise NormalkitError(f"map: expected one of {', '.join(MAPS)}, got {map_[:20]!r}", option="map")
    stem = Path(entry.name).stem
    normal = f"{stem}_normal{FORMATS[fmt] if map_ == 'normal' else '.png'}"
    return normal, f"{stem}_{map_}{FORMATS[fmt]}"


def command_line(entry: Entry, options: GenerateOptions, fmt: str = "png", map_: str = "normal") -> str:
    """The command that writes what the download holds (another map: beside the normal map, as --ao FILE)."""
    import shlex

    normal, name = _names(entry, fmt, map_)
    extra = [] if map_ == "normal" else [f"--{map_}", name]
    return shlex.join(["normalkit", "generate", entry.name, "-o", normal, *extra, *options.command_words()])


def normals(entry: Entry, options: GenerateOptions = DEFAULTS, *, max_size: int | None = None,
            bits: int | None = 8, rgba: bool = False) -> np.ndarray:
    """The map of an image for these options, as the command computes it. ``max_size`` gives a reduced
    preview (every k-th texel, slopes and blur scaled so it looks like the full map); None is full size.
    ``rgba`` gives (H, W, 4) with alpha 255, written by the kernel itself (what the page draws)."""
    from ..ops.maps import height_for, normals_for

    pixels = entry.pixels
    step = 1
    if max_size and max(pixels.shape[:2]) > max_size:
        step = int(np.ceil(max(pixels.shape[:2]) / max_size))
        options = options.replace(strength=options.strength / step, blur=options.blur / step)
    o = options
    key = (entry.id, step, *o.stage_values("height"))  # the options declared as read by the height stage
    height = entry.heights.get(key)
    if height is None:  # a slider that moves strength or the kernel reuses the height
        if step > 1:
            pixels = np.ascontiguousarray(pixels[::step, ::step])
        height = height_for(pixels, o)
        with _height_lock:
            entry.heights.clear()  # one height per image is kept: the one the sliders are working on
            entry.heights[key] = height
    out = None
    if rgba:
        out = np.empty(np.shape(height)[:2] + (4,), np.uint8 if bits == 8 else np.uint16)
        out[..., 3] = 255 if bits == 8 else 65535
    return normals_for(height, o, bits=bits, out=out)


def download(entry: Entry, options: GenerateOptions, fmt: str, map_: str = "normal") -> tuple[bytes, str]:
    """(file bytes, file name): what ``normalkit generate`` writes for this image and these options (the normal
    map, or the map ``--ao`` etc. writes beside it), made by the same operation on the image's own file."""
    from ..ops import generate

    normal, name = _names(entry, fmt, map_)
    with tempfile.TemporaryDirectory(prefix="normalkit-dl-") as tmp:
        out, wanted = Path(tmp) / normal, Path(tmp) / name
        try:
            generate(entry.path, out, options, also=None if map_ == "normal" else {map_: wanted})
        except NormalkitError as exc:  # the paths as the page knows them: never a server path
            text = str(exc).replace(str(wanted), name).replace(str(out), normal).replace(str(entry.path), entry.name)
            raise NormalkitError(text, option=exc.option) from None
        return wanted.read_bytes(), name
