"""USD (.usd, .usda, .usdc, .usdz) into and out of a :class:`~normalkit.scene.Scene`, through Pixar's
``usd-core``.

Read (docs/conventions.md, "USD"): every ``UsdGeom.Mesh`` (points, face counts and indices, ``orientation``),
its normals (the ``primvars:normals`` primvar over the ``normals`` attribute, any interpolation) and its
texture-coordinate primvars (``st`` first, then the others by name, indexed or not, any interpolation), a
``primvars:tangents`` (float4, w the handedness: what :func:`write_usd` writes), the transform to the world,
the stage's up axis and ``metersPerUnit`` (to glTF's Y-up metres), and the bound ``UsdPreviewSurface``:
``diffuseColor``, ``emissiveColor``, ``roughness``, ``metallic`` and ``occlusion`` (values or textures: the
channel a float input reads and its texture's ``scale``; roughness and metallic become glTF's one
metallic-roughness image, packed when they are not one file's G and B) and the ``normal`` texture with its UV
set (the ``UsdPrimvarReader_float2`` feeding it). Corners become vertices as :mod:`normalkit.io._corners` says (the v
flip of ``st`` included). A mesh with a subdivision
scheme is read as its control cage (not subdivided). Layers and textures outside the model's folder (or its
.usdz package) are refused before the stage is composed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import NormalkitError
from ..scene import ImageData, Instance, Material, Scene, TextureRef

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
WRITE_USD_SUFFIXES = (".usda", ".usdc", ".usd")


def _pxr(p: Path):
    try:
        from pxr import Usd  # noqa: F401
    except ImportError:
        raise NormalkitError(f"{p}: reading and writing USD needs usd-core (pip install usd-core)") from None
    import pxr

    return pxr


def _check_layers(p: Path) -> None:
    """Every layer the file composes (sublayers, references, payloads) must lie in its folder or package."""
    from pxr import Sdf

    folder = p.resolve().parent
    seen: set[str] = set()
    todo = [str(p.resolve())]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        try:
            layer = Sdf.Layer.FindOrOpen(path)
        except Exception as exc:  # pxr raises Tf errors of its own kinds
            raise NormalkitError(f"{p}: not a readable USD file ({_first_line(exc)})") from None
        if layer is None:
            raise NormalkitError(f"{p}: not a readable USD file")
        for dep in layer.GetCompositionAssetDependencies():
            if not dep:
                continue
            if "[" in path or path.endswith(".usdz"):  # inside a package: its own files
                continue
            target = (Path(path).parent / dep).resolve()
            if folder != target and folder not in target.parents:
                raise NormalkitError(f"{p}: layer {dep[:80]!r}: outside the model's folder; refused")
            todo.append(str(target))


def _first_line(exc: BaseException) -> str:
    try:
        text = " ".join(str(exc).split())
    except Exception:  # pxr's messages can hold bytes that are not UTF-8 (a damaged file's)
        text = type(exc).__name__
    return "".join(c if c.isprintable() else "?" for c in text)[:300]


def read_usd(path: Path) -> Scene:
    p = Path(path)
    if not p.is_file():
        raise NormalkitError(f"{p}: no such file")
    _pxr(p)
    from pxr import Usd, UsdGeom

    _check_layers(p)
    try:
        stage = Usd.Stage.Open(str(p))
    except Exception as exc:
        raise NormalkitError(f"{p}: not a readable USD file ({_first_line(exc)})") from None
    if stage is None:
        raise NormalkitError(f"{p}: not a readable USD file")
    up = UsdGeom.GetStageUpAxis(stage)
    meters = float(UsdGeom.GetStageMetersPerUnit(stage)) or 1.0
    root = np.eye(4) * meters
    root[3, 3] = 1.0
    if up == UsdGeom.Tokens.z:  # Z-up to glTF's Y-up: (x, y, z) -> (x, z, -y)
        root = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], np.float64) @ root
    materials: list[Material] = []
    images: list[ImageData] = []
    mat_of: dict[str, tuple[int, list[str]]] = {}
    image_of: dict[str, int] = {}
    instances: list[Instance] = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        imageable = UsdGeom.Imageable(prim)
        if imageable.ComputeVisibility() == UsdGeom.Tokens.invisible:
            continue
        world = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()),
                         np.float64).T  # USD's matrices act on row vectors
        mi, sets = _material(p, prim, materials, images, mat_of, image_of)
        mesh = _mesh(p, prim, mi, sets)
        if mesh is not None:
            name = prim.GetParent().GetName() if prim.GetName() in ("Geometry", "mesh", "Mesh") else prim.GetName()
            instances.append(Instance(mesh, root @ world, (-1, -1), name=str(name)))
    if not instances:
        raise NormalkitError(f"{p}: holds no meshes")
    return Scene(instances=instances, materials=materials or [Material(name="default")], images=images, path=str(p),
                 shading="pbr" if materials else "phong")


def _interpolated(p: Path, name: str, values: np.ndarray, indices: np.ndarray | None, interpolation: str,
                  counts: np.ndarray, corners_points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A primvar as (values, one index per face corner)."""
    n_corner = len(corners_points)
    if interpolation in ("vertex", "varying"):
        element = corners_points
    elif interpolation == "faceVarying":
        element = np.arange(n_corner)
    elif interpolation == "uniform":
        element = np.repeat(np.arange(len(counts)), counts)
    elif interpolation == "constant":
        element = np.zeros(n_corner, np.int64)
    else:
        return None
    idx = element if indices is None else (indices[element] if len(indices) > element.max(initial=-1) else None)
    if idx is None or (len(idx) and (idx.min() < 0 or idx.max() >= len(values))):
        raise NormalkitError(f"{p}: {name}: its {interpolation} values do not cover the mesh's faces")
    return values, idx.astype(np.int64)


def _values(p: Path, what: str, value, dtype, width: int = 0) -> np.ndarray:
    """An attribute's value as an array of ``dtype``: (N,) for width 0, (N, width) for a width, (N, its own width)
    for -1 (None is empty). A value of another kind (a string, an unregistered type a damaged layer declares) is
    refused with one line naming the attribute."""
    try:
        a = np.asarray(value if value is not None else [], dtype)
        if width == 0:
            return a.reshape(-1)
        return a.reshape(len(a), -1) if width < 0 else a.reshape(-1, width)
    except (TypeError, ValueError):
        raise NormalkitError(f"{p}: {what}: holds {type(value).__name__} values, not numbers") from None


def _mesh(p: Path, prim, mi: int | None, sets: list[str]):
    from pxr import UsdGeom

    from ._corners import MAX_CORNERS, corner_meshes

    mesh = UsdGeom.Mesh(prim)
    where = f"{prim.GetPath()}"
    points = _values(p, f"{where} points", mesh.GetPointsAttr().Get(), np.float64, 3)
    counts = _values(p, f"{where} faceVertexCounts", mesh.GetFaceVertexCountsAttr().Get(), np.int64)
    corners = _values(p, f"{where} faceVertexIndices", mesh.GetFaceVertexIndicesAttr().Get(), np.int64)
    if len(points) == 0 or len(counts) == 0:
        return None
    if counts.sum() != len(corners) or (counts < 0).any() or len(corners) > MAX_CORNERS:
        raise NormalkitError(f"{p}: {where}: faceVertexCounts do not add up to faceVertexIndices")
    if corners.min() < 0 or corners.max() >= len(points):
        raise NormalkitError(f"{p}: {where}: faceVertexIndices point outside its points")
    begin = np.cumsum(counts) - counts
    if mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded:  # reverse each face's corners
        order = np.concatenate([b + np.arange(c)[::-1] for b, c in zip(begin, counts, strict=True)])
        corners = corners[order]
    arrays: dict[str, np.ndarray] = {"pos_v": points.astype(np.float32), "pos_i": corners,
                                     "faces": np.stack([begin, counts], -1),
                                     "fmat": np.zeros(len(counts), np.int64)}
    api = UsdGeom.PrimvarsAPI(prim)

    def primvar(pv) -> tuple[np.ndarray, np.ndarray] | None:
        values = pv.Get()
        if values is None:
            return None
        values = _values(p, f"{where} {pv.GetName()}", values, np.float64, -1)
        indices = _values(p, f"{where} {pv.GetName()} indices", pv.GetIndices(), np.int64) if pv.IsIndexed() else None
        return _interpolated(p, f"{where} {pv.GetName()}", values, indices, pv.GetInterpolation(), counts, corners)

    normals = None
    pv = api.GetPrimvar("normals")
    if pv and pv.HasValue():
        normals = primvar(pv)
    elif mesh.GetNormalsAttr().HasValue():
        values = _values(p, f"{where} normals", mesh.GetNormalsAttr().Get(), np.float64, 3)
        normals = _interpolated(p, f"{where} normals", values, None, mesh.GetNormalsInterpolation(), counts, corners)
    if normals is not None:
        arrays["nrm_v"], arrays["nrm_i"] = normals[0].astype(np.float32), normals[1]
    texcoords = [pv for pv in api.GetPrimvars() if pv.GetTypeName().role == "TextureCoordinate"
                 or str(pv.GetTypeName()) in ("texCoord2f[]", "float2[]") and pv.GetPrimvarName() in ("st", "uv")]
    texcoords.sort(key=lambda pv: (pv.GetPrimvarName() != (sets[0] if sets else "st"), pv.GetPrimvarName() != "st",
                                   str(pv.GetPrimvarName())))
    uv_sets: list[dict] = []
    for pv in texcoords:
        got = primvar(pv)
        if got is None or got[0].shape[1] != 2:
            continue
        arrays[f"uv{len(uv_sets)}_v"], arrays[f"uv{len(uv_sets)}_i"] = got[0].astype(np.float32), got[1]
        uv_sets.append({"name": str(pv.GetPrimvarName())})
    tan = api.GetPrimvar("tangents")
    if tan and tan.HasValue() and normals is not None and uv_sets:
        got = primvar(tan)
        if got is not None and got[0].shape[1] == 4:
            t = got[0][got[1]][:, :3]
            n = normals[0][normals[1]]
            b = got[0][got[1]][:, 3:4] * np.cross(n, t)
            ident = np.arange(len(corners))
            arrays["tan0_v"], arrays["tan0_i"] = t.astype(np.float32), ident
            arrays["bit0_v"], arrays["bit0_i"] = b.astype(np.float32), ident
    meshes = corner_meshes(p, where, arrays, len(uv_sets), [] if mi is None else [mi])
    if not meshes:
        return None
    m = meshes[0][0]
    return m.with_(material=mi, name=str(prim.GetPath()))


def _material(p: Path, prim, materials: list, images: list, mat_of: dict, image_of: dict) -> tuple[int | None, list]:
    """The bound UsdPreviewSurface as a Material (its index), and the UV set names its textures read."""
    from pxr import UsdShade

    bound = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
    if not bound:
        return None, []
    key = str(bound.GetPath())
    if key in mat_of:
        return mat_of[key]
    surface = bound.ComputeSurfaceSource()[0]
    values: dict = {"base_color": (1.0, 1.0, 1.0, 1.0), "roughness": 0.5, "metallic": 0.0, "emissive": (0.0, 0.0, 0.0),
                    "occlusion": 1.0}
    sets: list[str] = []
    textures: dict[str, tuple[int, str] | None] = {}
    reads: dict[str, tuple[str, float]] = {}  # a float input's texture: the channel read and its scale
    scales: dict[str, tuple[float, ...]] = {}  # each texture's scale (rgba): glTF's factor times the texture
    if surface and surface.GetIdAttr().Get() == "UsdPreviewSurface":
        for name in ("diffuseColor", "emissiveColor", "normal", "occlusion", "roughness", "metallic", "opacity"):
            inp = surface.GetInput(name)
            if not inp:
                continue
            src = inp.GetConnectedSource() if inp.HasConnectedSource() else None
            if src:
                shader = UsdShade.Shader(src[0].GetPrim())
                if shader.GetIdAttr().Get() == "UsdUVTexture":
                    textures[name] = _texture(p, shader, images, image_of)
                    if textures[name] is not None:
                        sets.append(textures[name][1])  # type: ignore[index]
                        channel = str(src[1]) if str(src[1]) in ("r", "g", "b", "a") else "r"
                        sc = shader.GetInput("scale").Get() if shader.GetInput("scale") else None
                        reads[name] = (channel, 1.0 if sc is None else float(sc["rgba".index(channel)]))
                        scales[name] = (1.0, 1.0, 1.0, 1.0) if sc is None else tuple(float(c) for c in sc)
            elif inp.Get() is not None:
                v = inp.Get()
                if name == "diffuseColor":
                    values["base_color"] = (float(v[0]), float(v[1]), float(v[2]), 1.0)
                elif name == "emissiveColor":
                    values["emissive"] = (float(v[0]), float(v[1]), float(v[2]))
                elif name in ("roughness", "metallic", "occlusion"):
                    values[name] = float(np.clip(v, 0, 1))
    base, normal, glow = textures.get("diffuseColor"), textures.get("normal"), textures.get("emissiveColor")
    normal_scale = 1.0
    if normal is not None:  # a UsdUVTexture's scale (2k, 2k, 2, 1): glTF's normal scale k on x and y
        shader = UsdShade.Shader(surface.GetInput("normal").GetConnectedSource()[0].GetPrim())
        sc = shader.GetInput("scale").Get() if shader.GetInput("scale") else None
        if sc is not None and float(sc[2]) != 0:
            normal_scale = float(sc[0]) / float(sc[2])
    mr = _metallic_roughness(p, textures, reads, values, images)
    occlusion = textures.get("occlusion")
    if occlusion is not None and reads["occlusion"][0] != "r":  # glTF's occlusion is the red channel
        occlusion = (_channels(p, images, {0: (occlusion[0], reads["occlusion"][0])}), occlusion[1])
    mat = Material(name=bound.GetPrim().GetName(),
                   base_color=values["base_color"] if base is None else scales["diffuseColor"],  # type: ignore[arg-type]
                   base_color_texture=None if base is None else TextureRef(base[0]),
                   normal_texture=None if normal is None else TextureRef(normal[0], scale=normal_scale),
                   roughness=values["roughness"], metallic=values["metallic"],
                   metallic_roughness_texture=None if mr is None else TextureRef(mr),
                   occlusion_texture=None if occlusion is None else TextureRef(occlusion[0],
                                                                               scale=reads["occlusion"][1]),
                   emissive=values["emissive"] if glow is None else scales["emissiveColor"][:3],  # type: ignore[arg-type]
                   emissive_texture=None if glow is None else TextureRef(glow[0]))
    mat_of[key] = (len(materials), sets)
    materials.append(mat)
    return mat_of[key]


def _metallic_roughness(p: Path, textures: dict, reads: dict, values: dict, images: list) -> int | None:
    """glTF's metallic-roughness image (roughness in G, metalness in B) for UsdPreviewSurface's two float inputs.
    The image as stored where both read one file's G and B (three.js writes them so); else one packed from the
    channels they read (an input without a texture: 255 there, its value as glTF's factor). Sets the factors."""
    rough, metal = textures.get("roughness"), textures.get("metallic")
    if rough is None and metal is None:
        return None
    for name, tex in (("roughness", rough), ("metallic", metal)):
        values[name] = reads[name][1] if tex is not None else values[name]
    if (rough is not None and metal is not None and rough[0] == metal[0]
            and reads["roughness"][0] == "g" and reads["metallic"][0] == "b"):
        return int(rough[0])
    return _channels(p, images, {1: (rough[0], reads["roughness"][0]) if rough else None,
                              2: (metal[0], reads["metallic"][0]) if metal else None})


def _channels(p: Path, images: list, picks: dict) -> int:
    """A new RGB image whose channel c is channel picks[c] = (image, "r"|"g"|"b"|"a") of an existing image (255
    where picks[c] is None or absent): glTF packs what USD reads from separate channels or files."""
    from .images import decode_image_bytes

    planes: dict[int, np.ndarray] = {}
    for c, pick in picks.items():
        if pick is not None:
            px = decode_image_bytes(images[pick[0]].data, what=f"{p}: texture {images[pick[0]].name}")
            px = px[..., None] if px.ndim == 2 else px
            planes[c] = px[..., min("rgba".index(pick[1]), px.shape[-1] - 1)]
    shape = next(iter(planes.values())).shape
    if any(pl.shape != shape for pl in planes.values()):
        raise NormalkitError(f"{p}: the textures one material reads for roughness, metallic or occlusion differ in "
                             "size")
    out = np.full(shape + (3,), 255, np.uint8)
    for c, pl in planes.items():
        out[..., c] = pl if pl.dtype == np.uint8 else (pl.astype(np.float64) / 257.0).round().astype(np.uint8)
    images.append(ImageData(b"", "image/png", "packed", pixels=out))
    return len(images) - 1


def _texture(p: Path, shader, images: list, image_of: dict) -> tuple[int, str] | None:
    """A UsdUVTexture's image (its bytes, from the package or the model's folder) and the UV set it reads."""
    from pxr import UsdShade

    f = shader.GetInput("file")
    asset = f.Get() if f else None
    if asset is None or not asset.path:
        return None
    varname = "st"
    st = shader.GetInput("st")
    if st and st.HasConnectedSource():
        reader = UsdShade.Shader(st.GetConnectedSource()[0].GetPrim())
        while reader and reader.GetIdAttr().Get() == "UsdTransform2d":  # three.js puts a transform between
            inp = reader.GetInput("in")
            if not (inp and inp.HasConnectedSource()):
                break
            reader = UsdShade.Shader(inp.GetConnectedSource()[0].GetPrim())
        vn = reader.GetInput("varname") if reader else None
        if vn and vn.Get():
            varname = str(vn.Get())
    resolved = asset.resolvedPath or ""
    if resolved not in image_of:
        data = _asset_bytes(p, asset.path, resolved)
        if data is None:
            return None
        image_of[resolved] = len(images)
        images.append(ImageData(data, "image/png" if data.startswith(b"\x89PNG") else "image/jpeg",
                                os.path.basename(asset.path)))
    return image_of[resolved], varname


def _asset_bytes(p: Path, authored: str, resolved: str) -> bytes | None:
    if "[" in resolved and resolved.endswith("]"):  # package[inner]: read from the .usdz (a zip archive)
        import zipfile

        package, inner = resolved[:-1].split("[", 1)
        try:
            with zipfile.ZipFile(package) as z:
                return z.read(inner) if inner in z.namelist() else None
        except (OSError, zipfile.BadZipFile, KeyError):
            raise NormalkitError(f"{p}: texture {authored[:80]!r}: cannot be read from the package") from None
    if not resolved:
        return None
    folder = p.resolve().parent
    target = Path(resolved).resolve()
    if folder not in target.parents:
        raise NormalkitError(f"{p}: texture {authored[:80]!r}: outside the model's folder; refused")
    return target.read_bytes() if target.is_file() else None


# ---------------------------------------------------------------- writing
def write_usd(path: str | os.PathLike, scene: Scene, *, overwrite: bool = False) -> Path:
    """Write the scene as USD: .usda (text) or .usdc/.usd (binary) with its textures in ``<stem>_textures/``
    beside it, or .usdz (one package, made by UsdUtils). Y-up, metres, one Xform and Mesh per instance
    (triangles; normals and ``st`` per vertex; ``primvars:tangents`` float4, w the handedness; subdivision
    "none"), each material a UsdPreviewSurface with its factors and textures: base colour and emission (sRGB, the
    factor as the texture's scale), normal (scale 2 and bias -1, times glTF's normal scale in x and y),
    occlusion (R, its strength as scale and bias), roughness and metalness (G and B of glTF's one image, the
    factors as scales). Nothing is left half-written."""
    import shutil
    import tempfile

    from ._atomic import check_writable

    p = Path(path)
    _pxr(p)
    suffix = p.suffix.lower()
    final = check_writable(p, overwrite=overwrite)
    textures_dir = final.parent / f"{final.stem}_textures"
    with tempfile.TemporaryDirectory(prefix=f".{final.stem}.", dir=final.parent) as tmp:
        work = Path(tmp)
        layer = work / (final.stem + (".usdc" if suffix == ".usdz" else suffix))
        files = _write_textures(scene, work / textures_dir.name)
        _write_stage(layer, scene, {i: f"./{textures_dir.name}/{name}" for i, name in files.items()})
        if suffix == ".usdz":
            from pxr import UsdUtils

            package = work / "package.usdz"
            if not UsdUtils.CreateNewUsdzPackage(str(layer), str(package)):
                raise NormalkitError(f"{final}: USD could not make the .usdz package")
            os.replace(package, final)
        else:
            if files:
                if textures_dir.exists():
                    if not overwrite:
                        raise NormalkitError(f"{textures_dir}: exists (overwrite=True replaces it)",
                                             file=str(textures_dir))
                    shutil.rmtree(textures_dir)
                os.replace(work / textures_dir.name, textures_dir)
            os.replace(layer, final)
    return final


def _write_textures(scene: Scene, folder: Path) -> dict[int, str]:
    """The images the materials use, as files (their own bytes, or PNG of in-memory pixels): index -> name."""
    used = sorted({ref.image for m in scene.materials for _, ref, _ in _texture_slots(m)
                   if ref is not None and 0 <= ref.image < len(scene.images)})
    names: dict[int, str] = {}
    for i in used:
        im = scene.images[i]
        if im.data:
            data, ext = im.data, ".jpg" if im.data.startswith(b"\xff\xd8") else ".png"
        else:
            from .png import encode_png

            px = np.asarray(im.pixels)
            if px.dtype.kind == "f":
                px = np.round(np.clip(px, 0, 1) * 255).astype(np.uint8)
            data, ext = encode_png(px), ".png"
        folder.mkdir(exist_ok=True)
        names[i] = f"image{i}{ext}"
        (folder / names[i]).write_bytes(data)
    return names


def _texture_slots(material: Material) -> list[tuple[str, TextureRef | None, str]]:
    """UsdPreviewSurface's inputs a glTF material's textures feed: (input, texture, the output it reads)."""
    mr = material.metallic_roughness_texture
    return [("diffuseColor", material.base_color_texture, "rgb"), ("emissiveColor", material.emissive_texture, "rgb"),
            ("normal", material.normal_texture, "rgb"), ("occlusion", material.occlusion_texture, "r"),
            ("roughness", mr, "g"), ("metallic", mr, "b")]


def _texture_scale_bias(slot: str, material: Material, ref: TextureRef) -> tuple[tuple | None, tuple | None]:
    """A UsdUVTexture's scale and bias for glTF's factors: the normal's rgb * 2 - 1 (times the normal scale on x
    and y), occlusion 1 + strength (r - 1), the other factors as scale (a texture replaces the input's value)."""
    if slot == "normal":
        k = float(ref.scale)
        return (2 * k, 2 * k, 2.0, 1.0), (-k, -k, -1.0, 0.0)
    if slot == "occlusion":
        s = float(ref.scale)
        return (s, s, s, 1.0), (1 - s, 1 - s, 1 - s, 0.0)
    if slot == "emissiveColor":
        e = [float(c) * float(material.emissive_strength) for c in material.emissive]
        return (*e, 1.0), None
    if slot == "diffuseColor":
        return tuple(float(c) for c in material.base_color), None
    f = float(material.roughness if slot == "roughness" else material.metallic)
    return (f, f, f, 1.0), None


def _prim_names(names: list[str], fallback: str, taken: set[str] | None = None) -> list[str]:
    """USD prim names that keep the given names (``Material_MR`` stays ``Material_MR``): made valid identifiers
    where they are not (``wheel.001`` -> ``wheel_001``), ``fallback<i>`` for an empty one, ``_2``, ``_3`` ... where
    two are equal."""
    from pxr import Tf

    used = set(taken or ())
    out = []
    for i, name in enumerate(names):
        base = Tf.MakeValidIdentifier(name[:60]) if name else f"{fallback}{i}"
        pick, n = base, 1
        while pick in used:
            n += 1
            pick = f"{base}_{n}"
        used.add(pick)
        out.append(pick)
    return out


def _write_stage(layer: Path, scene: Scene, texture_paths: dict[int, str]) -> None:
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

    stage = Usd.Stage.CreateNew(str(layer))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, "/Root")
    stage.SetDefaultPrim(root.GetPrim())
    mats = []
    material_names = _prim_names([m.name for m in scene.materials], "material")
    for i, material in enumerate(scene.materials):
        where = f"/Root/Materials/{material_names[i]}"
        mat = UsdShade.Material.Define(stage, where)
        shader = UsdShade.Shader.Define(stage, f"{where}/surface")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*material.base_color[:3]))
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(material.roughness))
        shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(material.metallic))
        glow = tuple(float(c) * float(material.emissive_strength) for c in material.emissive)
        shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*glow))
        for slot, ref, channel in _texture_slots(material):
            if ref is None or ref.image not in texture_paths:
                continue
            reader = UsdShade.Shader.Define(stage, f"{where}/{slot}_st")
            reader.CreateIdAttr("UsdPrimvarReader_float2")
            reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st" if ref.texcoord == 0 else
                                                                         f"st{ref.texcoord}")
            tex = UsdShade.Shader.Define(stage, f"{where}/{slot}_texture")
            tex.CreateIdAttr("UsdUVTexture")
            tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(texture_paths[ref.image]))
            tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
            tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
            tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
            srgb = slot in ("diffuseColor", "emissiveColor")
            tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB" if srgb else "raw")
            scale, bias = _texture_scale_bias(slot, material, ref)
            if scale is not None:
                tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*scale))
            if bias is not None:
                tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*bias))
            if channel == "rgb":
                out = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
                kind = Sdf.ValueTypeNames.Normal3f if slot == "normal" else Sdf.ValueTypeNames.Color3f
            else:
                out = tex.CreateOutput(channel, Sdf.ValueTypeNames.Float)
                kind = Sdf.ValueTypeNames.Float
            (shader.GetInput(slot) or shader.CreateInput(slot, kind)).ConnectToSource(out)
        mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        mats.append(mat)
    node_names = _prim_names([inst.name or inst.mesh.name for inst in scene.instances], "mesh", taken={"Materials"})
    for k, inst in enumerate(scene.instances):
        m = inst.mesh
        xf = UsdGeom.Xform.Define(stage, f"/Root/{node_names[k]}")  # the node's name, as the reader gives it back
        xf.AddTransformOp().Set(Gf.Matrix4d(np.asarray(inst.world, np.float64).T.tolist()))
        mesh = UsdGeom.Mesh.Define(stage, f"/Root/{node_names[k]}/mesh")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(m.positions, np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(m.faces), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.ascontiguousarray(m.faces.reshape(-1), np.int32)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        api = UsdGeom.PrimvarsAPI(mesh)
        if m.normals is not None:
            n = api.CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.vertex)
            n.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(m.normals, np.float32)))
        for j, uv in enumerate(m.uvs):
            st = np.stack([uv[:, 0], 1.0 - uv[:, 1]], -1).astype(np.float32)
            pv = api.CreatePrimvar("st" if j == 0 else f"st{j}", Sdf.ValueTypeNames.TexCoord2fArray,
                                   UsdGeom.Tokens.vertex)
            pv.Set(Vt.Vec2fArray.FromNumpy(st))
        if m.tangents is not None:
            pv = api.CreatePrimvar("tangents", Sdf.ValueTypeNames.Float4Array, UsdGeom.Tokens.vertex)
            pv.Set(Vt.Vec4fArray.FromNumpy(np.ascontiguousarray(m.tangents, np.float32)))
        if m.material is not None and 0 <= m.material < len(mats):
            UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mats[m.material])
    stage.GetRootLayer().Save()
