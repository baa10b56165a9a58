"""Checks of a glTF document before any of it is used: every reference, type, count and transform.

One pass over the JSON after parsing, in the spirit of the Khronos validator: an index that points nowhere, a
componentType or type that does not exist, a negative count or offset, a sparse accessor larger than its
accessor, a non-finite transform or a node graph that is not a forest is refused with one message that says
where (``nodes[3].children[0]: node 9 does not exist``). The readers after it can index without fear, and
nothing dangling is written back out.
"""

from __future__ import annotations

import math
from pathlib import Path

from ...errors import NormalkitError
from .constants import (
    COMPONENT_SIZE,
    COMPONENT_TYPES,
    INDEX_TYPES,
    MAX_ZERO_BYTES,
    SUPPORTED_EXTENSIONS,
    TYPE_COMPONENTS,
)


class _Check:
    def __init__(self, doc, path: Path):
        self.doc, self.path = doc, path

    def fail(self, where: str, problem: str) -> NormalkitError:
        return NormalkitError(f"{self.path}: {where}: {problem}")

    def ref(self, where: str, index, kind: str) -> None:
        items = getattr(self.doc, kind) or []
        if index is None:
            return
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(items):
            raise self.fail(where, f"{kind[:-1]} {index!r} does not exist ({len(items)} in the file)")

    def whole(self, where: str, value, *, lo: int = 0, required: bool = False) -> None:
        if value is None and required:
            raise self.fail(where, "is required")
        if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < lo):
            raise self.fail(where, f"expected a whole number >= {lo}, got {value!r}")

    def factor(self, where: str, value, lo: float = 0.0, hi: float = math.inf) -> None:
        """An optional number in [lo, hi] (glTF's factors, cutoffs and strengths)."""
        if value is None:
            return
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
                and lo <= value <= hi):
            span = f"{lo:g} to {hi:g}" if math.isfinite(hi) else f">= {lo:g}"
            raise self.fail(where, f"expected a number {span}, got {value!r}")

    def numbers(self, where: str, values, count: int, lo: float = -math.inf, hi: float = math.inf) -> None:
        """An optional list of ``count`` finite numbers, each in [lo, hi] (the spec's range, as the Khronos
        validator reports it: one rule for every bounded field)."""
        if values is None:
            return
        ok = isinstance(values, (list, tuple)) and len(values) == count and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)
        if not ok:
            raise self.fail(where, f"expected {count} finite numbers")
        if any(not lo <= v <= hi for v in values):
            raise self.fail(where, f"expected {count} numbers from {lo:g} to {hi:g}, got "
                                   f"{[round(float(v), 6) for v in values]}")


def _kinds(c: _Check, doc) -> None:
    """pygltflib parses without a schema: a number where an object belongs stays a number. Check the kinds."""
    import pygltflib as g

    lists = {"accessors": g.Accessor, "bufferViews": g.BufferView, "buffers": g.Buffer, "meshes": g.Mesh,
             "nodes": g.Node, "materials": g.Material, "textures": g.Texture, "images": g.Image,
             "scenes": g.Scene, "samplers": g.Sampler, "skins": g.Skin, "animations": g.Animation}
    for name, cls in lists.items():
        items = getattr(doc, name)
        if items is None:
            continue
        if not isinstance(items, list):
            raise c.fail(name, "expected a list")
        for i, item in enumerate(items):
            if not isinstance(item, cls):
                raise c.fail(f"{name}[{i}]", "expected an object")
    for mi, mesh in enumerate(doc.meshes or []):
        if not isinstance(mesh.primitives, list) or not all(isinstance(p, g.Primitive) for p in mesh.primitives):
            raise c.fail(f"meshes[{mi}].primitives", "expected a list of objects")
        for pi, prim in enumerate(mesh.primitives):
            if not isinstance(prim.attributes, g.Attributes):
                raise c.fail(f"meshes[{mi}].primitives[{pi}].attributes", "expected an object")
    for i, a in enumerate(doc.accessors or []):
        if a.sparse is not None and not (isinstance(a.sparse, g.Sparse) and
                                         isinstance(a.sparse.indices, (g.AccessorSparseIndices, type(None))) and
                                         isinstance(a.sparse.values, (g.AccessorSparseValues, type(None)))):
            raise c.fail(f"accessors[{i}].sparse", "expected an object with indices and values")
    for i, m in enumerate(doc.materials or []):
        if m.pbrMetallicRoughness is not None and not isinstance(m.pbrMetallicRoughness, g.PbrMetallicRoughness):
            raise c.fail(f"materials[{i}].pbrMetallicRoughness", "expected an object")
    for i, node in enumerate(doc.nodes or []):
        if node.children is not None and not isinstance(node.children, list):
            raise c.fail(f"nodes[{i}].children", "expected a list")
    for i, sc in enumerate(doc.scenes or []):
        if sc.nodes is not None and not isinstance(sc.nodes, list):
            raise c.fail(f"scenes[{i}].nodes", "expected a list")


def check_document(doc, path: Path) -> None:
    """Raise :class:`NormalkitError` naming the first problem of ``doc`` (a pygltflib.GLTF2), if any."""
    c = _Check(doc, path)
    _kinds(c, doc)
    required = doc.extensionsRequired or []
    if not isinstance(required, list) or not all(isinstance(e, str) for e in required):
        raise c.fail("extensionsRequired", "expected a list of names")
    missing = [e for e in required if e not in SUPPORTED_EXTENSIONS]
    if missing:
        raise c.fail("extensionsRequired", f"{', '.join(m[:60] for m in missing[:3])} cannot be read without support "
                                           f"normalkit does not have (it reads {', '.join(SUPPORTED_EXTENSIONS)})")
    for i, b in enumerate(doc.buffers or []):
        c.whole(f"buffers[{i}].byteLength", b.byteLength, lo=1, required=True)
    for i, v in enumerate(doc.bufferViews or []):
        w = f"bufferViews[{i}]"
        if v.buffer is None:
            raise c.fail(w, "has no buffer")
        c.ref(f"{w}.buffer", v.buffer, "buffers")
        c.whole(f"{w}.byteOffset", v.byteOffset)
        c.whole(f"{w}.byteLength", v.byteLength, lo=1, required=True)
        if v.byteStride is not None and (not isinstance(v.byteStride, int) or not 4 <= v.byteStride <= 252
                                         or v.byteStride % 4):
            raise c.fail(f"{w}.byteStride", f"expected a multiple of 4 from 4 to 252, got {v.byteStride!r}")
    zero_bytes = 0
    for i, a in enumerate(doc.accessors or []):
        w = f"accessors[{i}]"
        if not isinstance(a.componentType, int) or a.componentType not in COMPONENT_TYPES:
            raise c.fail(f"{w}.componentType", f"{a.componentType!r} is not a glTF component type")
        if not isinstance(a.type, str) or a.type not in TYPE_COMPONENTS:
            raise c.fail(f"{w}.type", f"{a.type!r} is not a glTF accessor type")
        c.whole(f"{w}.count", a.count, lo=1, required=True)
        c.whole(f"{w}.byteOffset", a.byteOffset)
        c.ref(f"{w}.bufferView", a.bufferView, "bufferViews")
        size = a.count * COMPONENT_SIZE[a.componentType] * TYPE_COMPONENTS[a.type]
        if a.bufferView is None:
            zero_bytes += size
            if zero_bytes > MAX_ZERO_BYTES:
                raise c.fail(w, f"accessors without a bufferView would take {zero_bytes} bytes of zeros "
                                f"(at most {MAX_ZERO_BYTES})")
        sp = a.sparse
        if sp is not None:
            c.whole(f"{w}.sparse.count", sp.count, lo=1, required=True)
            if sp.count > a.count:
                raise c.fail(f"{w}.sparse.count", f"{sp.count} substitutions for {a.count} elements")
            if sp.indices is None or sp.values is None or sp.indices.bufferView is None or \
                    sp.values.bufferView is None:
                raise c.fail(f"{w}.sparse", "needs indices and values, each with a bufferView")
            c.ref(f"{w}.sparse.indices.bufferView", sp.indices.bufferView, "bufferViews")
            c.ref(f"{w}.sparse.values.bufferView", sp.values.bufferView, "bufferViews")
            c.whole(f"{w}.sparse.indices.byteOffset", sp.indices.byteOffset)
            c.whole(f"{w}.sparse.values.byteOffset", sp.values.byteOffset)
            if not isinstance(sp.indices.componentType, int) or sp.indices.componentType not in INDEX_TYPES:
                raise c.fail(f"{w}.sparse.indices.componentType", f"{sp.indices.componentType!r} is not an "
                                                                   "unsigned integer type")
    for i, im in enumerate(doc.images or []):
        c.ref(f"images[{i}].bufferView", im.bufferView, "bufferViews")
    for i, t in enumerate(doc.textures or []):
        c.ref(f"textures[{i}].source", t.source, "images")
        c.ref(f"textures[{i}].sampler", t.sampler, "samplers")
    for i, m in enumerate(doc.materials or []):
        pbr = m.pbrMetallicRoughness
        w = f"materials[{i}]"
        if pbr is not None:
            c.numbers(f"{w}.pbrMetallicRoughness.baseColorFactor", pbr.baseColorFactor, 4, 0, 1)
            c.factor(f"{w}.pbrMetallicRoughness.metallicFactor", pbr.metallicFactor, 0, 1)
            c.factor(f"{w}.pbrMetallicRoughness.roughnessFactor", pbr.roughnessFactor, 0, 1)
        c.numbers(f"{w}.emissiveFactor", m.emissiveFactor, 3, 0, 1)
        c.factor(f"{w}.alphaCutoff", m.alphaCutoff)
        if m.alphaMode is not None and m.alphaMode not in ("OPAQUE", "MASK", "BLEND"):
            raise c.fail(f"{w}.alphaMode", f"expected OPAQUE, MASK or BLEND, got {m.alphaMode!r}")
        if m.occlusionTexture is not None:
            c.factor(f"{w}.occlusionTexture.strength", m.occlusionTexture.strength, 0, 1)
        exts = m.extensions if m.extensions is not None else {}
        if not isinstance(exts, dict):
            raise c.fail(f"{w}.extensions", "expected an object")
        strength = exts.get("KHR_materials_emissive_strength")
        if strength is not None:
            if not isinstance(strength, dict):
                raise c.fail(f"{w}.extensions.KHR_materials_emissive_strength", "expected an object")
            c.factor(f"{w}.extensions.KHR_materials_emissive_strength.emissiveStrength",
                     strength.get("emissiveStrength"))
        for name, info in texture_infos(m).items():
            if info is not None:
                c.ref(f"materials[{i}].{name}.index", info.index, "textures")
                c.whole(f"materials[{i}].{name}.texCoord", info.texCoord)
                _texture_transform(c, f"materials[{i}].{name}", info.extensions)
        nt = m.normalTexture
        if nt is not None and nt.scale is not None and not (isinstance(nt.scale, (int, float))
                                                          and math.isfinite(nt.scale)):
            raise c.fail(f"materials[{i}].normalTexture.scale", f"expected a finite number, got {nt.scale!r}")
    _lights(c, doc)
    for mi, mesh in enumerate(doc.meshes or []):
        if not mesh.primitives:
            raise c.fail(f"meshes[{mi}]", "has no primitives")
        for pi, prim in enumerate(mesh.primitives):
            w = f"meshes[{mi}].primitives[{pi}]"
            c.ref(f"{w}.material", prim.material, "materials")
            c.ref(f"{w}.indices", prim.indices, "accessors")
            if prim.indices is not None:
                acc = doc.accessors[prim.indices]
                if acc.componentType not in INDEX_TYPES or acc.type != "SCALAR":
                    raise c.fail(f"{w}.indices", "must be an unsigned integer SCALAR accessor")
            for name, want in (("POSITION", "VEC3"), ("NORMAL", "VEC3"), ("TANGENT", "VEC4")):
                k = getattr(prim.attributes, name, None)
                c.ref(f"{w}.attributes.{name}", k, "accessors")
                if k is not None and (doc.accessors[k].type != want or doc.accessors[k].componentType != 5126):
                    raise c.fail(f"{w}.attributes.{name}", f"must be a float {want} accessor")
            for k in range(8):
                uv = getattr(prim.attributes, f"TEXCOORD_{k}", None)
                c.ref(f"{w}.attributes.TEXCOORD_{k}", uv, "accessors")
                if uv is not None and doc.accessors[uv].type != "VEC2":
                    raise c.fail(f"{w}.attributes.TEXCOORD_{k}", "must be a VEC2 accessor")
            if prim.material is not None:
                _texcoord_sets(c, w, prim, prim.material, doc.materials[prim.material])
    nodes = doc.nodes or []
    parent: dict[int, int] = {}
    for ni, node in enumerate(nodes):
        w = f"nodes[{ni}]"
        c.ref(f"{w}.mesh", node.mesh, "meshes")
        c.ref(f"{w}.skin", node.skin, "skins")
        c.numbers(f"{w}.matrix", node.matrix, 16)
        c.numbers(f"{w}.translation", node.translation, 3)
        c.numbers(f"{w}.rotation", node.rotation, 4)
        c.numbers(f"{w}.scale", node.scale, 3)
        for k, child in enumerate(node.children or []):
            c.ref(f"{w}.children[{k}]", child, "nodes")
            if child in parent or child == ni:
                raise c.fail(f"{w}.children[{k}]", f"node {child} already has a parent: the nodes must form trees")
            parent[child] = ni
    for ni in range(len(nodes)):  # every chain of parents ends: no cycles
        seen, n = set(), ni
        while n in parent:
            if n in seen:
                raise c.fail(f"nodes[{ni}]", "is part of a cycle of children")
            seen.add(n)
            n = parent[n]
    if doc.scene is not None:
        c.ref("scene", doc.scene, "scenes")
    for si, sc in enumerate(doc.scenes or []):
        for k, root in enumerate(sc.nodes or []):
            c.ref(f"scenes[{si}].nodes[{k}]", root, "nodes")
            if root in parent:
                raise c.fail(f"scenes[{si}].nodes[{k}]", f"node {root} is a child of node {parent[root]}, not a root")
    for ai, anim in enumerate(doc.animations or []):
        for k, s in enumerate(anim.samplers or []):
            c.ref(f"animations[{ai}].samplers[{k}].input", s.input, "accessors")
            c.ref(f"animations[{ai}].samplers[{k}].output", s.output, "accessors")
        for k, ch in enumerate(anim.channels or []):
            if ch.target is not None:
                c.ref(f"animations[{ai}].channels[{k}].target.node", ch.target.node, "nodes")
    for si, skin in enumerate(doc.skins or []):
        c.ref(f"skins[{si}].inverseBindMatrices", skin.inverseBindMatrices, "accessors")
        for k, j in enumerate(skin.joints or []):
            c.ref(f"skins[{si}].joints[{k}]", j, "nodes")


def texture_infos(m) -> dict:
    """A pygltflib material's five core texture references by property name (None where absent)."""
    pbr = m.pbrMetallicRoughness
    return {"baseColorTexture": pbr.baseColorTexture if pbr is not None else None,
            "metallicRoughnessTexture": pbr.metallicRoughnessTexture if pbr is not None else None,
            "normalTexture": m.normalTexture, "occlusionTexture": m.occlusionTexture,
            "emissiveTexture": m.emissiveTexture}


def texcoord_of(info) -> int:
    """The texture-coordinate set a texture reference reads: KHR_texture_transform's texCoord overrides the
    reference's own, as that extension says."""
    transform = (info.extensions or {}).get("KHR_texture_transform") or {}
    return int(optional(transform, "texCoord", info.texCoord or 0))


def _texcoord_sets(c: _Check, where: str, prim, index: int, m) -> None:
    """Each texture of the primitive's material reads a texture-coordinate set the primitive has (the Khronos
    validator's MESH_PRIMITIVE_TOO_FEW_TEXCOORDS), and one that normalkit draws: 0 or 1."""
    for name, info in texture_infos(m).items():
        if info is None or info.index is None:
            continue
        k = texcoord_of(info)
        if getattr(prim.attributes, f"TEXCOORD_{k}", None) is None:
            raise c.fail(where, f"material {index}'s {name} reads TEXCOORD_{k}, which this primitive does not have")
        if k > 1:
            raise c.fail(where, f"material {index}'s {name} reads TEXCOORD_{k}: normalkit draws texture "
                                "coordinate sets 0 and 1 only")


def optional(d: dict, key: str, default):
    """An optional property of an extension's object: absent and JSON null both mean the default (pygltflib
    reads a null core property as None too)."""
    value = d.get(key)
    return default if value is None else value


def _texture_transform(c: _Check, where: str, extensions) -> None:
    """KHR_texture_transform on a texture reference: offset and scale of 2, rotation finite, texCoord >= 0."""
    if extensions is None:
        return
    if not isinstance(extensions, dict):
        raise c.fail(f"{where}.extensions", "expected an object")
    tt = extensions.get("KHR_texture_transform")
    if tt is None:
        return
    w = f"{where}.extensions.KHR_texture_transform"
    if not isinstance(tt, dict):
        raise c.fail(w, "expected an object")
    c.numbers(f"{w}.offset", tt.get("offset"), 2)
    c.numbers(f"{w}.scale", tt.get("scale"), 2)
    c.factor(f"{w}.rotation", tt.get("rotation"), -math.inf)
    c.whole(f"{w}.texCoord", tt.get("texCoord"))


def _lights(c: _Check, doc) -> None:
    """KHR_lights_punctual: the lights' fields and the nodes' references to them."""
    ext = (doc.extensions or {}).get("KHR_lights_punctual") if isinstance(doc.extensions, (dict, type(None))) else 0
    if ext is not None and not (isinstance(ext, dict) and isinstance(ext.get("lights", []), list)):
        raise c.fail("extensions.KHR_lights_punctual", "expected an object with a list of lights")
    lights = (ext or {}).get("lights", [])
    for i, d in enumerate(lights):
        w = f"extensions.KHR_lights_punctual.lights[{i}]"
        if not isinstance(d, dict):
            raise c.fail(w, "expected an object")
        if d.get("type") not in ("directional", "point", "spot"):
            raise c.fail(f"{w}.type", f"expected directional, point or spot, got {d.get('type')!r}")
        c.numbers(f"{w}.color", d.get("color"), 3, 0, 1)
        c.factor(f"{w}.intensity", d.get("intensity"))
        if d.get("range") is not None:
            c.factor(f"{w}.range", d["range"], 1e-30)
        if d["type"] == "spot":
            spot = d.get("spot")
            if not isinstance(spot, dict):
                raise c.fail(f"{w}.spot", "a spot light needs a spot object")
            c.factor(f"{w}.spot.innerConeAngle", spot.get("innerConeAngle"), 0, math.pi / 2)
            c.factor(f"{w}.spot.outerConeAngle", spot.get("outerConeAngle"), 0, math.pi / 2)
            inner, outer = optional(spot, "innerConeAngle", 0.0), optional(spot, "outerConeAngle", math.pi / 4)
            if not inner < outer:
                raise c.fail(f"{w}.spot", f"innerConeAngle ({inner}) must be less than outerConeAngle ({outer})")
    for i, node in enumerate(doc.nodes or []):
        ref = (node.extensions or {}).get("KHR_lights_punctual") if isinstance(node.extensions, dict) else None
        if ref is None:
            continue
        index = ref.get("light") if isinstance(ref, dict) else None
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(lights):
            raise c.fail(f"nodes[{i}].extensions.KHR_lights_punctual.light",
                         f"light {index!r} does not exist ({len(lights)} in the file)")
