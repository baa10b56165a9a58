"""Writing glTF 2.0 / GLB: the document that was read is kept (nodes, materials, textures, animations...) and
the vertex data of every primitive replaced with the scene's meshes, TANGENT included, then the buffers are
compacted so the file holds only what is referenced; images are embedded. A scene made in Python gets a new
document (its materials, lights and images)."""

from __future__ import annotations

import base64
import copy
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ...errors import NormalkitError
from ...mesh import Mesh
from ...scene import Material, Scene, TextureRef
from .._atomic import atomic_path
from .constants import COMPONENT_DTYPES
from .extensions import light_def, light_matrix, texture_transform_def, transformed
from .read import _Reader, read_gltf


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
    dtype = np.dtype(COMPONENT_DTYPES[a.componentType])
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
    from ..png import encode_png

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
        doc.nodes.append(pygltflib.Node(mesh=k, matrix=world, name=inst.name or inst.mesh.name or None))
        doc.scenes[0].nodes.append(k)
    if scene.lights:
        doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_lights_punctual"]
        doc.extensions = {"KHR_lights_punctual": {"lights": [light_def(lt) for lt in scene.lights]}}
        for i, lt in enumerate(scene.lights):
            doc.nodes.append(pygltflib.Node(name=lt.name or f"light{i}", matrix=light_matrix(lt),
                                            extensions={"KHR_lights_punctual": {"light": i}}))
            doc.scenes[0].nodes.append(len(doc.nodes) - 1)
    if any(m.emissive_strength != 1.0 for m in scene.materials):
        doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_materials_emissive_strength"]
    refs = [r for m in scene.materials for r in (m.base_color_texture, m.normal_texture, m.metallic_roughness_texture,
                                                 m.occlusion_texture, m.emissive_texture) if r is not None]
    if any(transformed(r) for r in refs):
        doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_texture_transform"]
    return doc


def _texture_info(ref: TextureRef | None, slot: str):
    import pygltflib

    if ref is None:
        return None
    cls = {"normalTexture": pygltflib.NormalMaterialTexture, "occlusionTexture": pygltflib.OcclusionTextureInfo}.get(
        slot, pygltflib.TextureInfo)
    info = cls(index=ref.image, texCoord=ref.texcoord or None)
    if slot == "normalTexture":
        info.scale = ref.scale
    elif slot == "occlusionTexture":
        info.strength = ref.scale  # the same factor, by the slot's own name
    if transformed(ref):
        info.extensions = texture_transform_def(ref)
    return info


def _material_def(m: Material, i: int):
    """The glTF material for a :class:`Material` (the inverse of ``_material``)."""
    import pygltflib

    out = pygltflib.Material(
        name=m.name or f"material{i}", doubleSided=m.double_sided, alphaMode=m.alpha_mode,
        alphaCutoff=m.alpha_cutoff if m.alpha_mode == "MASK" else None, emissiveFactor=list(m.emissive),
        pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
            baseColorFactor=list(m.base_color), metallicFactor=m.metallic, roughnessFactor=m.roughness,
            baseColorTexture=_texture_info(m.base_color_texture, "baseColorTexture"),
            metallicRoughnessTexture=_texture_info(m.metallic_roughness_texture, "metallicRoughnessTexture")),
        normalTexture=_texture_info(m.normal_texture, "normalTexture"),
        occlusionTexture=_texture_info(m.occlusion_texture, "occlusionTexture"),
        emissiveTexture=_texture_info(m.emissive_texture, "emissiveTexture"))
    if m.emissive_strength != 1.0:
        out.extensions = {"KHR_materials_emissive_strength": {"emissiveStrength": m.emissive_strength}}
    return out
