"""glTF 2.0 / GLB reading and writing with pygltflib.

Reading decodes every accessor the way the spec says (byte stride, normalised integers, sparse
substitution), places each primitive by its node's world matrix, and collects metallic-roughness
materials (every core texture with its texCoord and KHR_texture_transform, emission with
KHR_materials_emissive_strength, alpha mode, doubleSided; other material extensions are listed as
unsupported), KHR_lights_punctual lights placed by their nodes, and images (embedded, data: URIs, or
files beside the asset; a URI that leaves the asset's folder is refused).

Writing keeps the document that was read (nodes, materials, textures, animations...) and replaces
the vertex data of every primitive with the scene's meshes, TANGENT included, then compacts the
buffers so the file holds only what is referenced; images are embedded.
"""

from __future__ import annotations

import base64
import contextlib
import copy
import os
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError
from ..mesh import Mesh
from ..scene import ImageData, Instance, Light, Material, Scene, TextureRef
from ._atomic import atomic_path
from .gltf_check import check_document, optional, texcoord_of

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class _Reader:
    def __init__(self, path: Path):
        import pygltflib

        self.path = path
        blob = path.read_bytes() if path.is_file() else b""
        if not blob:
            raise NormalkitError(f"{path}: {'no such file' if not path.exists() else 'file is empty (0 bytes)'}")
        if path.suffix.lower() == ".glb":
            self._check_glb(blob)
        try:
            self.doc = pygltflib.GLTF2().load_from_bytes(blob) if path.suffix.lower() == ".glb" else \
                pygltflib.GLTF2().from_json(blob.decode("utf-8"))
        except NormalkitError:
            raise
        except Exception as exc:
            raise NormalkitError(f"{path}: not a readable glTF file ({type(exc).__name__}: {str(exc)[:200]})") \
                from None
        if not isinstance(self.doc, pygltflib.GLTF2):
            raise NormalkitError(f"{path}: not a readable glTF file (no document in it)")

        check_document(self.doc, path)
        self.buffers = [self._buffer(i, b) for i, b in enumerate(self.doc.buffers or [])]

    def _check_glb(self, blob: bytes) -> None:
        if len(blob) < 20 or blob[:4] != b"glTF":
            raise NormalkitError(f"{self.path}: not a GLB file (bad header)")
        version = struct.unpack_from("<I", blob, 4)[0]
        if version != 2:
            raise NormalkitError(f"{self.path}: GLB container version {version}; glTF 2.0 files use version 2")
        total = struct.unpack_from("<I", blob, 8)[0]
        if total > len(blob):
            raise NormalkitError(f"{self.path}: truncated GLB: header says {total} bytes, file has {len(blob)}")

    def _resolve(self, uri: str, what: str) -> bytes:
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1])
            except Exception:
                raise NormalkitError(f"{self.path}: {what}: malformed data: URI") from None
        rel = unquote(uri)
        folder = self.path.parent.resolve()
        target = (folder / rel).resolve()
        if os.path.isabs(rel) or "://" in rel or folder not in target.parents:
            raise NormalkitError(f"{self.path}: {what}: URI {uri!r} leaves the asset's folder; refused")
        if not target.is_file():
            raise NormalkitError(f"{self.path}: {what}: file {rel!r} not found")
        return target.read_bytes()

    def _buffer(self, i: int, b) -> bytes:
        if b.uri is None:
            data = self.doc.binary_blob() or b""
        else:
            data = self._resolve(b.uri, f"buffers[{i}]")
        if len(data) < (b.byteLength or 0):
            raise NormalkitError(f"{self.path}: buffers[{i}] holds {len(data)} bytes, byteLength says {b.byteLength}")
        return data

    def _view_bytes(self, index: int, what: str) -> tuple[bytes, int, int]:
        views = self.doc.bufferViews or []
        if not 0 <= index < len(views):
            raise NormalkitError(f"{self.path}: {what}: bufferView {index} does not exist")
        v = views[index]
        data = self.buffers[v.buffer]
        start, length = v.byteOffset or 0, v.byteLength
        if start + length > len(data):
            raise NormalkitError(f"{self.path}: {what}: bufferView {index} ends at byte {start + length}, "
                                 f"past the end of its buffer ({len(data)} bytes)")
        return data, start, length

    def accessor(self, index: int, what: str) -> NDArray:
        """Decode accessor ``index`` to an array (count, ncomp): float32, or uint32 for indices."""
        accs = self.doc.accessors or []
        if index is None or not 0 <= index < len(accs):
            raise NormalkitError(f"{self.path}: {what}: accessor {index} does not exist")
        a = accs[index]
        dtype, ncomp = np.dtype(_COMPONENT[a.componentType]), _NCOMP[a.type]
        item = dtype.itemsize * ncomp
        if a.bufferView is None:
            out = np.zeros((a.count, ncomp), dtype)
        else:
            data, start, length = self._view_bytes(a.bufferView, what)
            stride = self.doc.bufferViews[a.bufferView].byteStride or item
            offset = start + (a.byteOffset or 0)
            need = (a.count - 1) * stride + item if a.count else 0
            if (a.byteOffset or 0) + need > length:
                raise NormalkitError(f"{self.path}: {what}: accessor {index} needs {need} bytes from offset "
                                     f"{a.byteOffset or 0}, its bufferView has {length}")
            out = np.ndarray((a.count, ncomp), dtype, buffer=data, offset=offset,
                             strides=(stride, dtype.itemsize)).copy()
        if a.sparse is not None and a.sparse.count:
            sp = a.sparse
            idata, istart, _ = self._view_bytes(sp.indices.bufferView, what + " (sparse indices)")
            vdata, vstart, _ = self._view_bytes(sp.values.bufferView, what + " (sparse values)")
            idx = np.frombuffer(idata, _COMPONENT[sp.indices.componentType], sp.count,
                                istart + (sp.indices.byteOffset or 0)).astype(np.int64)
            vals = np.frombuffer(vdata, dtype, sp.count * ncomp,
                                 vstart + (sp.values.byteOffset or 0)).reshape(-1, ncomp)
            if idx.size and idx.max() >= a.count:
                raise NormalkitError(f"{self.path}: {what}: sparse index {int(idx.max())} >= count {a.count}")
            out[idx] = vals
        if dtype.kind in "iu" and a.normalized:  # unorm: c / max; snorm: max(c / max, -1) (spec 3.11)
            top = np.float32(2 ** (8 * dtype.itemsize - (1 if dtype.kind == "i" else 0)) - 1)
            return np.maximum(out.astype(np.float32) / top, np.float32(-1.0))
        if dtype.kind in "iu":
            return out.astype(np.uint32 if what.endswith("indices") else np.float32)
        return out.astype(np.float32, copy=False)

    def image(self, i: int) -> ImageData:
        im = self.doc.images[i]
        if im.bufferView is not None:
            data, start, length = self._view_bytes(im.bufferView, f"images[{i}]")
            blob = data[start:start + length]
        elif im.uri:
            blob = self._resolve(im.uri, f"images[{i}]")
        else:
            raise NormalkitError(f"{self.path}: images[{i}] has neither a bufferView nor a uri")
        mime = im.mimeType or ("image/jpeg" if blob[:2] == b"\xff\xd8" else "image/png")
        from .images import _check_size, default_max_pixels, image_size

        what = f"{self.path}: images[{i}]"
        width, height = image_size(blob, what)  # the pixel limit holds for embedded images too
        _check_size(Path(what), width, height, default_max_pixels())
        return ImageData(blob, mime, im.name or "")


def _texture_ref(doc, info, *, scale: float = 1.0) -> TextureRef | None:
    if info is None or info.index is None:
        return None
    tex = doc.textures[info.index]
    if tex.source is None:
        return None
    ref = TextureRef(image=tex.source, texcoord=texcoord_of(info), scale=scale)
    ext = (info.extensions or {}).get("KHR_texture_transform")
    if ext:
        ref.offset = tuple(float(v) for v in optional(ext, "offset", (0.0, 0.0)))  # type: ignore[assignment]
        ref.rotation = float(optional(ext, "rotation", 0.0))
        ref.uv_scale = tuple(float(v) for v in optional(ext, "scale", (1.0, 1.0)))  # type: ignore[assignment]
    return ref


#: Material extensions drawn as the specification says; any other one a material uses is named as unsupported.
SUPPORTED_MATERIAL_EXTENSIONS = ("KHR_materials_emissive_strength",)
#: Document-level extensions normalkit reads (textures' KHR_texture_transform included).
SUPPORTED_EXTENSIONS = ("KHR_lights_punctual", "KHR_texture_transform", "KHR_materials_emissive_strength")


def _material(doc, m) -> Material:
    pbr = m.pbrMetallicRoughness
    nt, ot = m.normalTexture, m.occlusionTexture
    exts = m.extensions or {}
    strength = exts.get("KHR_materials_emissive_strength", {}) or {}
    return Material(
        name=m.name or "",
        base_color=tuple(pbr.baseColorFactor) if pbr and pbr.baseColorFactor else (1.0, 1.0, 1.0, 1.0),
        base_color_texture=_texture_ref(doc, pbr.baseColorTexture) if pbr else None,
        normal_texture=_texture_ref(doc, nt, scale=nt.scale if nt is not None and nt.scale is not None else 1.0),
        metallic=float(pbr.metallicFactor if pbr and pbr.metallicFactor is not None else 1.0),
        roughness=float(pbr.roughnessFactor if pbr and pbr.roughnessFactor is not None else 1.0),
        metallic_roughness_texture=_texture_ref(doc, pbr.metallicRoughnessTexture) if pbr else None,
        occlusion_texture=_texture_ref(doc, ot, scale=ot.strength if ot is not None and ot.strength is not None
                                       else 1.0),
        emissive=tuple(float(c) for c in (m.emissiveFactor or (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
        emissive_texture=_texture_ref(doc, m.emissiveTexture),
        emissive_strength=float(optional(strength, "emissiveStrength", 1.0)),
        alpha_mode=m.alphaMode or "OPAQUE",
        alpha_cutoff=float(m.alphaCutoff if m.alphaCutoff is not None else 0.5),
        double_sided=bool(m.doubleSided),
        unsupported=tuple(sorted(k for k in exts if k not in SUPPORTED_MATERIAL_EXTENSIONS)),
    )


def unsupported_features(scene: Scene) -> dict[str, list[str]]:
    """Extensions a glTF scene uses that normalkit does not draw: {extension: [where, ...]} (the materials'
    own lists, ``Material.unsupported``, then the document's other ``extensionsUsed``)."""
    found: dict[str, list[str]] = {}
    for i, m in enumerate(scene.materials):
        for k in m.unsupported:
            found.setdefault(k, []).append(f"material {i} {m.name!r}" if m.name else f"material {i}")
    used = scene.document.extensionsUsed if scene.document is not None else None
    for k in used or []:
        if k not in SUPPORTED_EXTENSIONS and k not in found:
            found[k] = ["the document"]
    return found


def _light(doc, index: int, world: NDArray, path: Path) -> Light:
    """KHR_lights_punctual light ``index`` (checked by ``check_document``), placed by its node's world matrix:
    it shines down the node's -Z."""
    d = doc.extensions["KHR_lights_punctual"]["lights"][index]
    axis = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise NormalkitError(f"{path}: KHR_lights_punctual light {index}: its node is scaled to nothing")
    axis /= norm
    spot = d.get("spot") or {}
    try:
        return Light(kind=d["type"], vector=tuple(-axis) if d["type"] == "directional" else tuple(world[:3, 3]),
                     color=tuple(float(v) for v in optional(d, "color", (1.0, 1.0, 1.0))),  # type: ignore[arg-type]
                     intensity=float(optional(d, "intensity", 1.0)), direction=tuple(axis),
                     range=d.get("range"), inner_cone=float(optional(spot, "innerConeAngle", 0.0)),
                     outer_cone=float(optional(spot, "outerConeAngle", np.pi / 4)), name=str(optional(d, "name", "")))
    except NormalkitError as exc:  # a world matrix that makes the light non-finite
        raise NormalkitError(f"{path}: KHR_lights_punctual light {index}: {exc}") from None


@contextlib.contextmanager
def _named(path: Path, what: str):
    """Errors of the mesh made from ``what`` name the file and the primitive."""
    try:
        yield
    except NormalkitError as exc:
        raise NormalkitError(f"{path}: {what}: {exc}") from None


def _local_matrix(node) -> NDArray:
    if node.matrix:
        return np.array(node.matrix, float).reshape(4, 4).T  # glTF stores column-major
    t = np.eye(4)
    if node.translation:
        t[:3, 3] = node.translation
    r = np.eye(4)
    if node.rotation:
        x, y, z, w = node.rotation
        r[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    s = np.eye(4)
    if node.scale:
        s[0, 0], s[1, 1], s[2, 2] = node.scale
    return t @ r @ s


def read_gltf(path: str | os.PathLike) -> Scene:
    """Read a .gltf or .glb file into a :class:`Scene` (meshes in their own space, world matrices apart)."""
    p = Path(path)
    r = _Reader(p)  # parses and checks the whole document (io/gltf_check.py): its own errors are not masked
    try:
        return _read_gltf(p, r)
    except (AttributeError, TypeError, KeyError, IndexError) as exc:  # a value of a kind the checks did not expect
        raise NormalkitError(f"{p}: malformed glTF document ({type(exc).__name__}: {str(exc)[:160]})") from None


def _read_gltf(p: Path, r: _Reader) -> Scene:
    doc = r.doc
    meshes: dict[tuple[int, int], Mesh] = {}

    def prim_mesh(mi: int, pi: int) -> Mesh:
        key = (mi, pi)
        if key not in meshes:
            prim = doc.meshes[mi].primitives[pi]
            what = f"meshes[{mi}].primitives[{pi}]"
            if prim.mode not in (None, 4):
                raise NormalkitError(f"{p}: {what}: mode {prim.mode} is not triangles (4)")
            attrs = prim.attributes
            if attrs.POSITION is None:
                raise NormalkitError(f"{p}: {what} has no POSITION")
            pos = r.accessor(attrs.POSITION, what + ".POSITION")
            n = len(pos)
            faces = (r.accessor(prim.indices, what + ".indices").reshape(-1) if prim.indices is not None
                     else np.arange(n, dtype=np.uint32))
            if len(faces) % 3:
                raise NormalkitError(f"{p}: {what}: {len(faces)} indices is not a whole number of triangles")
            if len(faces) and faces.max() >= n:
                raise NormalkitError(f"{p}: {what}: index {int(faces.max())} out of range for {n} vertices")
            uvs = []
            for k in range(8):
                acc = getattr(attrs, f"TEXCOORD_{k}", None)
                if acc is None:
                    break
                uvs.append(r.accessor(acc, f"{what}.TEXCOORD_{k}"))
            normals = r.accessor(attrs.NORMAL, what + ".NORMAL") if attrs.NORMAL is not None else None
            colors = None
            if getattr(attrs, "COLOR_0", None) is not None:
                c = r.accessor(attrs.COLOR_0, what + ".COLOR_0")
                if c.shape[1] not in (3, 4):
                    raise NormalkitError(f"{p}: {what}.COLOR_0: expected VEC3 or VEC4, got {c.shape[1]} components")
                colors = c if c.shape[1] == 4 else np.concatenate([c, np.ones((len(c), 1), np.float32)], axis=1)
            if normals is not None and not (np.einsum("ij,ij->i", normals, normals) > 1e-12).all():
                raise NormalkitError(f"{p}: {what}.NORMAL: holds zero-length normals; remove NORMAL to have "
                                     "them computed")
            gm = doc.meshes[mi]
            name = (gm.name or f"meshes[{mi}]") + (f" primitive {pi}" if len(gm.primitives) > 1 else "")
            with _named(p, what):
                meshes[key] = Mesh(
                    positions=pos, faces=faces.reshape(-1, 3).astype(np.int64), normals=normals, uvs=uvs,
                    tangents=r.accessor(attrs.TANGENT, what + ".TANGENT") if attrs.TANGENT is not None else None,
                    material=prim.material, name=name, colors=colors)
        return meshes[key]

    instances: list[Instance] = []
    lights: list[Light] = []

    def visit(ni: int, parent: NDArray, depth: int) -> None:
        if depth > 64:
            raise NormalkitError(f"{p}: node hierarchy deeper than 64 (a cycle?)")
        node = doc.nodes[ni]
        world = parent @ _local_matrix(node)
        if node.mesh is not None:
            for pi in range(len(doc.meshes[node.mesh].primitives)):
                instances.append(Instance(prim_mesh(node.mesh, pi), world, (node.mesh, pi)))
        light = ((node.extensions or {}).get("KHR_lights_punctual") or {}).get("light")
        if light is not None:
            lights.append(_light(doc, light, world, p))
        for c in node.children or []:
            visit(c, world, depth + 1)

    if doc.scenes:
        roots = doc.scenes[doc.scene or 0].nodes or []
    else:
        children = {c for nd in doc.nodes or [] for c in (nd.children or [])}
        roots = [i for i in range(len(doc.nodes or [])) if i not in children]
    for ni in roots:
        visit(ni, np.eye(4), 0)
    return Scene(instances=instances, materials=[_material(doc, m) for m in doc.materials or []],
                 images=[r.image(i) for i in range(len(doc.images or []))], lights=lights, document=doc, path=str(p))


# ---------------------------------------------------------------- writing
class _Blob:
    """The one output buffer: byte views appended with 4-byte alignment."""

    def __init__(self, doc):
        self.doc = doc
        self.data = bytearray()
        doc.bufferViews = []

    def view(self, payload: bytes, *, target: int | None = None, stride: int | None = None) -> int:
        import pygltflib

        while len(self.data) % 4:
            self.data.append(0)
        self.doc.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(payload),
                                                         target=target, byteStride=stride))
        self.data += payload
        return len(self.doc.bufferViews) - 1

    def accessor(self, array: NDArray, kind: str, *, target: int | None = None, minmax: bool = False) -> int:
        import pygltflib

        a = np.ascontiguousarray(array)
        comp = {np.dtype(np.float32): 5126, np.dtype(np.uint32): 5125, np.dtype(np.uint16): 5123}[a.dtype]
        acc = pygltflib.Accessor(bufferView=self.view(a.tobytes(), target=target), componentType=comp,
                                 count=len(a), type=kind)
        if minmax and len(a):
            acc.min = a.reshape(len(a), -1).min(axis=0).tolist()
            acc.max = a.reshape(len(a), -1).max(axis=0).tolist()
        self.doc.accessors.append(acc)
        return len(self.doc.accessors) - 1


def _copy_accessor(src_reader: _Reader | None, src_doc, index: int, blob: _Blob) -> int:
    """Copy an accessor that is not vertex data (skins, animations) into the new buffer, decoded."""
    a = src_doc.accessors[index]
    data = src_reader.accessor(index, f"accessors[{index}]") if src_reader else None
    if data is None:
        raise NormalkitError(f"accessors[{index}]: cannot be copied without its source")
    dtype = np.dtype(_COMPONENT[a.componentType])
    raw = data.astype(dtype) if not a.normalized else data
    new = copy.deepcopy(a)
    new.sparse = None
    new.byteOffset = None
    if a.normalized:
        new.componentType, new.normalized = 5126, False
        raw = data.astype(np.float32)
    new.bufferView = blob.view(np.ascontiguousarray(raw).tobytes())
    blob.doc.accessors.append(new)
    return len(blob.doc.accessors) - 1


def write_gltf(path: str | os.PathLike, scene: Scene, *, overwrite: bool = False) -> Path:
    """Write ``scene`` as .glb (binary) or .gltf (one JSON file, buffer as a data: URI), atomically.

    Every primitive gets the vertex data of its mesh in the scene: POSITION, NORMAL, TEXCOORD_n,
    TANGENT (VEC4 float, w = +-1) and indices; the rest of the source document is kept.
    """
    import pygltflib

    out = Path(path)
    if out.suffix.lower() not in (".glb", ".gltf"):
        raise NormalkitError(f"{out}: expected a .glb or .gltf file name")
    src = scene.document if scene.document is not None else _new_document(scene)
    reader = None
    if scene.document is not None and scene.path:
        reader = _Reader(Path(scene.path))
    doc = copy.deepcopy(src)
    doc.accessors = []
    blob = _Blob(doc)
    doc.buffers = [pygltflib.Buffer(byteLength=0)]
    meshes = scene.unique_meshes()
    for mi, gm in enumerate(doc.meshes or []):
        for pi, prim in enumerate(gm.primitives):
            m = meshes.get((mi, pi))
            if m is None:  # not placed in the scene: keep it by reading it again
                if reader is None:
                    raise NormalkitError(f"meshes[{mi}].primitives[{pi}]: no data to write")
                m = _reread(reader, mi, pi)
            attrs = pygltflib.Attributes()
            attrs.POSITION = blob.accessor(m.positions, "VEC3", target=34962, minmax=True)
            if m.normals is not None:
                attrs.NORMAL = blob.accessor(m.normals, "VEC3", target=34962)
            if m.tangents is not None:
                attrs.TANGENT = blob.accessor(m.tangents, "VEC4", target=34962)
            for k, uv in enumerate(m.uvs):
                setattr(attrs, f"TEXCOORD_{k}", blob.accessor(uv, "VEC2", target=34962))
            if m.colors is not None:
                attrs.COLOR_0 = blob.accessor(m.colors, "VEC4", target=34962)
            prim.attributes = attrs
            prim.targets = None  # morph targets are not carried through re-indexing
            prim.indices = blob.accessor(m.faces.reshape(-1).astype(np.uint32), "SCALAR", target=34963)
    for skin in doc.skins or []:
        if skin.inverseBindMatrices is not None:
            skin.inverseBindMatrices = _copy_accessor(reader, src, skin.inverseBindMatrices, blob)
    for anim in doc.animations or []:
        for s in anim.samplers:
            s.input = _copy_accessor(reader, src, s.input, blob)
            s.output = _copy_accessor(reader, src, s.output, blob)
    for i, im in enumerate(doc.images or []):
        data = scene.images[i]
        im.uri = None
        im.bufferView = blob.view(data.data or _encode_pixels(data.pixels))
        im.mimeType = data.mime_type if data.data else "image/png"
    doc.buffers[0].byteLength = len(blob.data)
    with atomic_path(out, overwrite=overwrite) as tmp:
        if out.suffix.lower() == ".glb":
            doc.set_binary_blob(bytes(blob.data))
            doc.buffers[0].uri = None
            doc.save_binary(str(tmp))
        else:
            doc.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(blob.data)).decode()
            tmp.write_text(doc.to_json())
    return out


def _encode_pixels(pixels) -> bytes:
    """PNG bytes for an in-memory image (float [0, 1] becomes 8-bit)."""
    from .png import encode_png

    a = np.asarray(pixels)
    if a.dtype.kind == "f":
        a = np.round(np.clip(a, 0, 1) * 255).astype(np.uint8)
    return encode_png(a, compression=6)


def _reread(reader: _Reader, mi: int, pi: int) -> Mesh:
    scene = read_gltf(reader.path)
    for inst in scene.instances:
        if inst.source == (mi, pi):
            return inst.mesh
    raise NormalkitError(f"{reader.path}: meshes[{mi}].primitives[{pi}] is placed by no node")


def _new_document(scene: Scene):
    """A minimal document for a scene that did not come from glTF: one node per instance."""
    import pygltflib

    doc = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="normalkit"))
    doc.scene = 0
    doc.scenes = [pygltflib.Scene(nodes=[])]
    doc.materials = [_material_def(m, i) for i, m in enumerate(scene.materials)]
    doc.images = [pygltflib.Image(mimeType=im.mime_type, name=im.name or None) for im in scene.images]
    doc.textures = [pygltflib.Texture(source=i) for i in range(len(scene.images))]
    doc.meshes = []
    doc.nodes = []
    for k, inst in enumerate(scene.instances):
        doc.meshes.append(pygltflib.Mesh(name=inst.mesh.name or None, primitives=[
            pygltflib.Primitive(attributes=pygltflib.Attributes(), material=inst.mesh.material)]))
        inst.source = (k, 0)
        world = None if np.allclose(inst.world, np.eye(4)) else np.asarray(inst.world, float).T.reshape(-1).tolist()
        doc.nodes.append(pygltflib.Node(mesh=k, matrix=world, name=inst.mesh.name or None))
        doc.scenes[0].nodes.append(k)
    if scene.lights:
        doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_lights_punctual"]
        doc.extensions = {"KHR_lights_punctual": {"lights": [_light_def(lt) for lt in scene.lights]}}
        for i, lt in enumerate(scene.lights):
            doc.nodes.append(pygltflib.Node(name=lt.name or f"light{i}", matrix=light_matrix(lt),
                                            extensions={"KHR_lights_punctual": {"light": i}}))
            doc.scenes[0].nodes.append(len(doc.nodes) - 1)
    if any(m.emissive_strength != 1.0 for m in scene.materials):
        doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_materials_emissive_strength"]
    refs = [r for m in scene.materials for r in (m.base_color_texture, m.normal_texture, m.metallic_roughness_texture,
                                                 m.occlusion_texture, m.emissive_texture) if r is not None]
    if any(_transformed(r) for r in refs):
        doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_texture_transform"]
    return doc


def _transformed(ref: TextureRef) -> bool:
    return ref.offset != (0.0, 0.0) or ref.rotation != 0.0 or tuple(ref.uv_scale) != (1.0, 1.0)


def _texture_info(ref: TextureRef | None, kind: str = "base"):
    import pygltflib

    if ref is None:
        return None
    cls = {"normal": pygltflib.NormalMaterialTexture, "occlusion": pygltflib.OcclusionTextureInfo}.get(
        kind, pygltflib.TextureInfo)
    info = cls(index=ref.image, texCoord=ref.texcoord or None)
    if kind == "normal":
        info.scale = ref.scale
    elif kind == "occlusion":
        info.strength = ref.scale
    if _transformed(ref):
        info.extensions = {"KHR_texture_transform": {"offset": list(ref.offset), "rotation": ref.rotation,
                                                     "scale": list(ref.uv_scale)}}
    return info


def _material_def(m: Material, i: int):
    """The glTF material for a :class:`Material` (the inverse of ``_material``)."""
    import pygltflib

    out = pygltflib.Material(
        name=m.name or f"material{i}", doubleSided=m.double_sided, alphaMode=m.alpha_mode,
        alphaCutoff=m.alpha_cutoff if m.alpha_mode == "MASK" else None, emissiveFactor=list(m.emissive),
        pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
            baseColorFactor=list(m.base_color), metallicFactor=m.metallic, roughnessFactor=m.roughness,
            baseColorTexture=_texture_info(m.base_color_texture),
            metallicRoughnessTexture=_texture_info(m.metallic_roughness_texture)),
        normalTexture=_texture_info(m.normal_texture, "normal"),
        occlusionTexture=_texture_info(m.occlusion_texture, "occlusion"),
        emissiveTexture=_texture_info(m.emissive_texture))
    if m.emissive_strength != 1.0:
        out.extensions = {"KHR_materials_emissive_strength": {"emissiveStrength": m.emissive_strength}}
    return out


def _light_def(lt: Light) -> dict:
    d: dict = {"type": lt.kind, "color": list(lt.color), "intensity": lt.intensity}
    if lt.name:
        d["name"] = lt.name
    if lt.range is not None and lt.kind != "directional":
        d["range"] = lt.range
    if lt.kind == "spot":
        d["spot"] = {"innerConeAngle": lt.inner_cone, "outerConeAngle": lt.outer_cone}
    return d


def light_matrix(lt: Light) -> list[float]:
    """A node matrix whose -Z is the light's direction, at the light's position (column-major)."""
    axis = -np.asarray(lt.vector, float) if lt.kind == "directional" else np.asarray(lt.direction, float)
    z = -axis / np.linalg.norm(axis)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    if lt.kind != "directional":
        m[:3, 3] = lt.vector
    return m.T.reshape(-1).tolist()
