"""OBJ's materials: the ``.mtl`` files an OBJ names with ``mtllib``, as glTF materials (docs/conventions.md, "OBJ").

What is read: ``Kd`` (the base colour, linear as MTL states it), ``map_Kd`` (the base-colour texture, sRGB;
a texture replaces the colour as FBX's does, so a textured base colour has factor 1), ``d`` / ``Tr`` (alpha),
``Ke`` / ``map_Ke`` (emission) and the normal map: ``norm``, or ``map_Bump`` / ``bump`` where that image is a
normal map (Blender's OBJ exporter writes its normal map as ``map_Bump``; a grey height bump map is not drawn).
Options of a map statement (``-bm 1.0``, ``-s 1 1 1`` ...) are skipped; the file name is the rest of the line.
Textures are read from the model's folder only (a path that leaves it is refused); a missing one is drawn
without, as viewers do. MTL's lighting is Blinn-Phong (``Ks``, ``Ns``), so an OBJ renders with ``phong``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import NormalkitError
from ..scene import ImageData, Material, TextureRef

#: words of a map statement that take this many values before the file name (the MTL spec's options)
_MAP_OPTIONS = {"-bm": 1, "-boost": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-clamp": 1,
                "-blendu": 1, "-blendv": 1, "-imfchan": 1, "-type": 1, "-cc": 1}


def beside_model(model: Path, rel: str, what: str = "texture") -> bytes | None:
    """A file a model names (a texture, an .mtl), read from the model's folder or below it only; None when
    it is missing (refused, naming the model, when the path leaves the folder)."""
    if not rel:
        return None
    folder = model.resolve().parent
    target = (folder / rel.replace("\\", "/")).resolve()
    if folder not in target.parents:
        raise NormalkitError(f"{model}: {what} {rel[:80]!r}: outside the model's folder; refused")
    return target.read_bytes() if target.is_file() else None


def mime_of(blob: bytes) -> str:
    """The MIME type of an encoded image, by its first bytes (PNG, JPEG, else unknown)."""
    if blob.startswith(b"\x89PNG"):
        return "image/png"
    if blob.startswith(b"\xff\xd8"):
        return "image/jpeg"
    return "application/octet-stream"


def _map_file(words: list[str]) -> str:
    """The file name of a map statement's arguments, past its options."""
    i = 0
    while i < len(words) and words[i].lower() in _MAP_OPTIONS:
        i += 1 + _MAP_OPTIONS[words[i].lower()]
    return " ".join(words[i:])


def _floats(path: Path, no: int, words: list[str], n: int) -> tuple[float, ...]:
    try:
        values = tuple(float(w) for w in words[:n])
    except ValueError:
        values = ()
    if len(values) < 1:
        raise NormalkitError(f"{path}: line {no}: expected {n} number(s), got {' '.join(words)[:60]!r}")
    return values + (values[-1],) * (n - len(values))  # "Kd 0.5" is grey


def _looks_like_normal_map(blob: bytes) -> bool:
    """Whether an image is a tangent-space normal map (mean close to (0.5, 0.5, 1) as stored), not a height."""
    import numpy as np

    from .images import decode_image_bytes

    try:
        a = decode_image_bytes(blob)
    except NormalkitError:
        return False
    if a.ndim != 3 or a.shape[2] < 3:
        return False
    top = 255.0 if a.dtype == np.uint8 else 65535.0 if a.dtype == np.uint16 else 1.0
    m = a[..., :3].reshape(-1, 3).mean(axis=0) / top
    return abs(m[0] - 0.5) < 0.15 and abs(m[1] - 0.5) < 0.15 and m[2] > 0.7


def read_obj_materials(obj: Path) -> tuple[dict[str, Material], list[ImageData]]:
    """The materials of the .mtl files an OBJ names, by name, and the images they use."""
    libs: list[str] = []
    for line in obj.read_bytes().splitlines():
        if line[:7] in (b"mtllib ", b"mtllib\t"):
            libs.append(line[7:].decode("utf-8", "replace").strip())
    materials: dict[str, Material] = {}
    images: list[ImageData] = []
    image_of: dict[str, int] = {}

    def image(rel: str, *, bump: bool = False) -> TextureRef | None:
        if rel not in image_of:
            blob = beside_model(obj, rel)
            if blob is None or (bump and not _looks_like_normal_map(blob)):
                return None
            image_of[rel] = len(images)
            images.append(ImageData(blob, mime_of(blob), Path(rel).name))
        return TextureRef(image_of[rel])

    for lib in libs:
        blob = beside_model(obj, lib, "material library")
        if blob is None:
            continue
        path = obj.parent / lib
        current: dict | None = None
        for no, raw in enumerate(blob.decode("utf-8", "replace").splitlines(), 1):
            words = raw.split()
            if not words or words[0].startswith("#"):
                continue
            key, rest = words[0].lower(), words[1:]
            if key == "newmtl":
                current = {"name": " ".join(rest)}
                materials[current["name"]] = Material(name=current["name"], roughness=0.5)
                continue
            if current is None:
                continue
            m = materials[current["name"]]
            if key == "kd":
                r, g, b = _floats(path, no, rest, 3)
                m.base_color = (r, g, b, m.base_color[3]) if m.base_color_texture is None else m.base_color
            elif key == "d":
                m.base_color = (*m.base_color[:3], _floats(path, no, rest, 1)[0])
            elif key == "tr":
                m.base_color = (*m.base_color[:3], 1.0 - _floats(path, no, rest, 1)[0])
            elif key == "ke":
                m.emissive = _floats(path, no, rest, 3)  # type: ignore[assignment]
            elif key == "map_kd":
                m.base_color_texture = image(_map_file(rest))
                if m.base_color_texture is not None:
                    m.base_color = (1.0, 1.0, 1.0, m.base_color[3])
            elif key == "map_ke":
                m.emissive_texture = image(_map_file(rest))
                if m.emissive_texture is not None:
                    m.emissive = (1.0, 1.0, 1.0)
            elif key == "norm":
                m.normal_texture = image(_map_file(rest)) or m.normal_texture
            elif key in ("map_bump", "bump") and m.normal_texture is None:
                m.normal_texture = image(_map_file(rest), bump=True)
            if m.alpha_mode == "OPAQUE" and m.base_color[3] < 1.0:
                m.alpha_mode = "BLEND"
    return materials, images
