"""Reading glTF 2.0 / GLB: every accessor decoded the way the spec says (byte stride, normalised integers,
sparse substitution), each primitive placed by its node's world matrix, the metallic-roughness materials (each
texture reference with its slot, texCoord and transform), lights and images (embedded, data: URIs, or files
beside the asset; a URI that leaves the asset's folder is refused). The document is checked first (check.py)."""

from __future__ import annotations

import base64
import contextlib
import os
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np
from numpy.typing import NDArray

from ...errors import NormalkitError
from ...mesh import Mesh
from ...scene import ImageData, Instance, Light, Material, Scene, TextureRef
from .check import check_document, optional, texcoord_of
from .constants import COMPONENT_DTYPES, TYPE_COMPONENTS
from .extensions import SUPPORTED_MATERIAL_EXTENSIONS, read_light, read_texture_transform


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
        dtype, ncomp = np.dtype(COMPONENT_DTYPES[a.componentType]), TYPE_COMPONENTS[a.type]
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
            idx = np.frombuffer(idata, COMPONENT_DTYPES[sp.indices.componentType], sp.count,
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
        from ..images import _check_size, default_max_pixels, image_size

        what = f"{self.path}: images[{i}]"
        width, height = image_size(blob, what)  # the pixel limit holds for embedded images too
        _check_size(Path(what), width, height, default_max_pixels())
        return ImageData(blob, mime, im.name or "")


def _texture_ref(doc, info, slot: str, *, scale: float = 1.0) -> TextureRef | None:
    if info is None or info.index is None:
        return None
    tex = doc.textures[info.index]
    if tex.source is None:
        return None
    return read_texture_transform(TextureRef(image=tex.source, texcoord=texcoord_of(info), scale=scale, slot=slot),
                                  info)


def _material(doc, m) -> Material:
    pbr = m.pbrMetallicRoughness
    nt, ot = m.normalTexture, m.occlusionTexture
    exts = m.extensions or {}
    strength = exts.get("KHR_materials_emissive_strength", {}) or {}
    return Material(
        name=m.name or "",
        base_color=tuple(pbr.baseColorFactor) if pbr and pbr.baseColorFactor else (1.0, 1.0, 1.0, 1.0),
        base_color_texture=_texture_ref(doc, pbr.baseColorTexture, "baseColorTexture") if pbr else None,
        normal_texture=_texture_ref(doc, nt, "normalTexture",
                                    scale=nt.scale if nt is not None and nt.scale is not None else 1.0),
        metallic=float(pbr.metallicFactor if pbr and pbr.metallicFactor is not None else 1.0),
        roughness=float(pbr.roughnessFactor if pbr and pbr.roughnessFactor is not None else 1.0),
        metallic_roughness_texture=_texture_ref(doc, pbr.metallicRoughnessTexture, "metallicRoughnessTexture")
        if pbr else None,
        occlusion_texture=_texture_ref(doc, ot, "occlusionTexture",
                                       scale=ot.strength if ot is not None and ot.strength is not None else 1.0),
        emissive=tuple(float(c) for c in (m.emissiveFactor or (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
        emissive_texture=_texture_ref(doc, m.emissiveTexture, "emissiveTexture"),
        emissive_strength=float(optional(strength, "emissiveStrength", 1.0)),
        alpha_mode=m.alphaMode or "OPAQUE",
        alpha_cutoff=float(m.alphaCutoff if m.alphaCutoff is not None else 0.5),
        double_sided=bool(m.doubleSided),
        unsupported=tuple(sorted(k for k in exts if k not in SUPPORTED_MATERIAL_EXTENSIONS)),
    )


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
    r = _Reader(p)  # parses and checks the whole document (gltf/check.py): its own errors are not masked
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
                instances.append(Instance(prim_mesh(node.mesh, pi), world, (node.mesh, pi), name=node.name or ""))
        light = ((node.extensions or {}).get("KHR_lights_punctual") or {}).get("light")
        if light is not None:
            lights.append(read_light(doc, light, world, p))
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
                 images=[r.image(i) for i in range(len(doc.images or []))], lights=lights, document=doc, path=str(p),
                 shading="pbr")  # glTF's materials are metallic-roughness, and a primitive without one too
