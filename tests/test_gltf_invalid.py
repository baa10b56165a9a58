"""An invalid-file corpus in the spirit of the Khronos glTF validator's: one file per class of error it
reports, each made from a valid file by one change, each refused with a message that says where."""

import copy
import json
import math

import numpy as np
import pytest

from normalkit.errors import NormalkitError
from normalkit.io import load_scene, write_gltf
from normalkit.mesh import uv_sphere
from normalkit.scene import Instance, Material, Scene, TextureRef
from normalkit.tangents import compute_tangents


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    m, _ = compute_tangents(uv_sphere(3, 4))
    from normalkit.scene import ImageData

    scene = Scene(instances=[Instance(m.with_(material=0), np.eye(4)), Instance(m.with_(material=0), np.eye(4))],
                  materials=[Material(name="m", normal_texture=TextureRef(0))],
                  images=[ImageData(b"", "image/png", "n", np.full((4, 4, 3), 128, np.uint8))])
    p = write_gltf(tmp_path_factory.mktemp("valid") / "v.gltf", scene)
    doc = json.loads(p.read_text())
    doc["nodes"].append({"name": "parent", "children": [1]})  # nodes: 0 and 2 are roots, 1 the child of 2
    doc["scenes"][0]["nodes"] = [0, 2]
    doc["extensionsUsed"] = ["KHR_lights_punctual"]
    doc["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"type": "spot", "intensity": 5.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}}]}}
    doc["nodes"].append({"name": "lamp", "translation": [0, 2, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}})
    doc["scenes"][0]["nodes"].append(3)
    return doc


def _set(doc, path, value):
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


# (validator's name for the class, the change, a fragment the message must hold)
CASES = [
    ("UNRESOLVED_REFERENCE node.mesh", (("nodes", 0, "mesh"), 7), "nodes[0].mesh"),
    ("UNRESOLVED_REFERENCE scene", (("scene",), 3), "scene"),
    ("UNRESOLVED_REFERENCE scene.nodes", (("scenes", 0, "nodes"), [0, 9]), "scenes[0].nodes[1]"),
    ("UNRESOLVED_REFERENCE normalTexture", (("materials", 0, "normalTexture", "index"), 5), "normalTexture.index"),
    ("UNRESOLVED_REFERENCE texture.source", (("textures", 0, "source"), 4), "textures[0].source"),
    ("UNRESOLVED_REFERENCE bufferView.buffer", (("bufferViews", 0, "buffer"), 2), "bufferViews[0].buffer"),
    ("UNRESOLVED_REFERENCE accessor.bufferView", (("accessors", 0, "bufferView"), 99), "accessors[0].bufferView"),
    ("UNRESOLVED_REFERENCE primitive.material", (("meshes", 0, "primitives", 0, "material"), 3), "material"),
    ("UNRESOLVED_REFERENCE attribute", (("meshes", 0, "primitives", 0, "attributes", "NORMAL"), 42), "NORMAL"),
    ("VALUE_NOT_IN_LIST componentType", (("accessors", 0, "componentType"), 5130), "componentType"),
    ("VALUE_NOT_IN_LIST type", (("accessors", 0, "type"), "VEC5"), "accessors[0].type"),
    ("VALUE_NOT_IN_RANGE count", (("accessors", 0, "count"), -1), "accessors[0].count"),
    ("VALUE_NOT_IN_RANGE byteOffset", (("accessors", 1, "byteOffset"), -4), "accessors[1].byteOffset"),
    ("VALUE_NOT_IN_RANGE byteStride", (("bufferViews", 0, "byteStride"), 3), "byteStride"),
    ("UNDEFINED_PROPERTY accessor.count", (("accessors", 0, "count"), None), "accessors[0].count"),
    ("MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT", (("accessors", -1, "componentType"), 5126), "indices"),
    ("MESH_PRIMITIVE_ACCESSOR_WITHOUT_BYTESTRIDE / TYPE_MISMATCH", (("accessors", 0, "type"), "VEC2"), "POSITION"),
    ("ACCESSOR_TOO_LONG", (("accessors", 0, "count"), 10**9), "accessor"),
    ("BUFFER_VIEW_TOO_LONG", (("bufferViews", 0, "byteLength"), 10**9), "bufferView"),
    ("NODE_MATRIX_NON_FINITE", (("nodes", 0, "matrix"), [math.nan] + [0.0] * 15), "nodes[0].matrix"),
    ("NODE_TRANSLATION_LENGTH", (("nodes", 0, "translation"), [1, 2]), "nodes[0].translation"),
    ("NODE_PARENT_OVERRIDE", (("nodes", 0, "children"), [1]), "already has a parent"),
    ("NODE_LOOP", (("nodes", 1, "children"), [2]), "cycle"),
    ("SCENE_NON_ROOT_NODE", (("scenes", 0, "nodes"), [0, 1]), "not a root"),
    ("SPARSE_INDICES_WITHOUT_BUFFERVIEW", (("accessors", 0, "sparse"), {"count": 2, "indices": {"componentType":
                                           5123}, "values": {"bufferView": 0}}), "sparse"),
    ("SPARSE_COUNT_TOO_LARGE", (("accessors", 0, "sparse"), {"count": 10**6, "indices": {"bufferView": 0,
                                "componentType": 5123}, "values": {"bufferView": 0}}), "sparse.count"),
    ("MATERIAL_SCALE_NON_FINITE", (("materials", 0, "normalTexture", "scale"), math.inf), "scale"),
    ("VALUE_NOT_IN_RANGE metallicFactor", (("materials", 0, "pbrMetallicRoughness", "metallicFactor"), 2.0),
     "metallicFactor"),
    ("ARRAY_LENGTH_NOT_IN_LIST emissiveFactor", (("materials", 0, "emissiveFactor"), [1, 0]), "emissiveFactor"),
    ("VALUE_NOT_IN_LIST alphaMode", (("materials", 0, "alphaMode"), "SOMETIMES"), "alphaMode"),
    ("VALUE_NOT_IN_RANGE alphaCutoff", (("materials", 0, "alphaCutoff"), -0.5), "alphaCutoff"),
    ("VALUE_NOT_IN_RANGE emissiveStrength", (("materials", 0, "extensions"),
                                             {"KHR_materials_emissive_strength": {"emissiveStrength": -1}}),
     "emissiveStrength"),
    ("UNRESOLVED_REFERENCE light", (("nodes", 3, "extensions", "KHR_lights_punctual", "light"), 4), "light 4"),
    ("VALUE_NOT_IN_LIST light type", (("extensions", "KHR_lights_punctual", "lights", 0, "type"), "area"), "type"),
    ("TYPE_MISMATCH light intensity", (("extensions", "KHR_lights_punctual", "lights", 0, "intensity"), "bright"),
     "intensity"),
    ("VALUE_NOT_IN_RANGE light range", (("extensions", "KHR_lights_punctual", "lights", 0, "range"), 0), "range"),
    ("KHR_LIGHTS_PUNCTUAL_LIGHT_SPOT_ANGLES", (("extensions", "KHR_lights_punctual", "lights", 0, "spot"),
                                               {"innerConeAngle": 0.7, "outerConeAngle": 0.5}), "innerConeAngle"),
    ("TYPE_MISMATCH KHR_texture_transform offset", (("materials", 0, "normalTexture", "extensions"),
                                                    {"KHR_texture_transform": {"offset": [0.5, "left"]}}),
     "normalTexture.extensions.KHR_texture_transform.offset"),
    ("ARRAY_LENGTH_NOT_IN_LIST KHR_texture_transform scale", (("materials", 0, "normalTexture", "extensions"),
                                                              {"KHR_texture_transform": {"scale": [1, 2, 3]}}),
     "KHR_texture_transform.scale"),
    ("TYPE_MISMATCH KHR_texture_transform rotation", (("materials", 0, "normalTexture", "extensions"),
                                                      {"KHR_texture_transform": {"rotation": "quarter"}}),
     "KHR_texture_transform.rotation"),
    ("MESH_PRIMITIVE_TOO_FEW_TEXCOORDS", (("materials", 0, "normalTexture", "texCoord"), 1), "TEXCOORD_1"),
    ("MESH_PRIMITIVE_TOO_FEW_TEXCOORDS (transform)", (("materials", 0, "normalTexture", "extensions"),
                                                      {"KHR_texture_transform": {"texCoord": 2}}), "TEXCOORD_2"),
    ("TYPE_MISMATCH KHR_texture_transform", (("materials", 0, "normalTexture", "extensions"),
                                             {"KHR_texture_transform": [1, 2]}), "KHR_texture_transform"),
    # a file that requires what normalkit cannot read (a Draco-compressed one renders as garbage otherwise)
    ("UNSUPPORTED_EXTENSION required Draco", (("extensionsRequired",), ["KHR_draco_mesh_compression"]),
     "extensionsRequired: KHR_draco_mesh_compression"),
    ("UNSUPPORTED_EXTENSION required meshopt", (("extensionsRequired",), ["EXT_meshopt_compression"]),
     "EXT_meshopt_compression"),
    # every bounded field by one rule: the spec's range, as the validator reports it
    ("VALUE_NOT_IN_RANGE baseColorFactor", (("materials", 0, "pbrMetallicRoughness"),
                                            {"baseColorFactor": [5, 5, 5, 1]}), "baseColorFactor"),
    ("VALUE_NOT_IN_RANGE baseColorFactor negative", (("materials", 0, "pbrMetallicRoughness"),
                                                     {"baseColorFactor": [0.5, -0.1, 0.5, 1]}), "baseColorFactor"),
    ("VALUE_NOT_IN_RANGE emissiveFactor huge", (("materials", 0, "emissiveFactor"), [1e308, 0, 0]),
     "emissiveFactor"),
    ("VALUE_NOT_IN_RANGE emissiveFactor negative", (("materials", 0, "emissiveFactor"), [-2, 0, 0]),
     "emissiveFactor"),
    ("VALUE_NOT_IN_RANGE light color", (("extensions", "KHR_lights_punctual", "lights", 0, "color"), [1, -1, 1]),
     "lights[0].color"),
]


@pytest.mark.parametrize("name, change, fragment", CASES, ids=[c[0] for c in CASES])
def test_each_invalid_file_is_refused_naming_the_problem(tmp_path, valid, name, change, fragment):
    doc = copy.deepcopy(valid)
    _set(doc, *change)
    p = tmp_path / "bad.gltf"
    p.write_text(json.dumps(doc))
    with pytest.raises(NormalkitError) as err:
        load_scene(p)
    assert fragment in str(err.value) and str(p) in str(err.value), str(err.value)


def test_the_unchanged_file_reads(tmp_path, valid):
    p = tmp_path / "good.gltf"
    p.write_text(json.dumps(valid))
    scene = load_scene(p)
    assert len(scene.instances) == 2 and [lt.kind for lt in scene.lights] == ["spot"]


def test_null_in_an_extension_means_the_default(tmp_path, valid):
    """As pygltflib reads a null core property (absent), a null in an extension's object is its default."""
    doc = copy.deepcopy(valid)
    doc["extensions"]["KHR_lights_punctual"]["lights"][0].update(intensity=None, color=None,
                                                                 spot={"innerConeAngle": None, "outerConeAngle": 0.5})
    doc["materials"][0]["normalTexture"]["extensions"] = {"KHR_texture_transform": {"rotation": None, "scale": None}}
    doc["materials"][0]["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": None}}
    p = tmp_path / "nulls.gltf"
    p.write_text(json.dumps(doc))
    scene = load_scene(p)
    light, mat = scene.lights[0], scene.materials[0]
    assert (light.intensity, light.color, light.inner_cone, light.outer_cone) == (1.0, (1.0, 1.0, 1.0), 0.0, 0.5)
    assert mat.normal_texture is not None and (mat.normal_texture.rotation, mat.normal_texture.uv_scale) == (
        0.0, (1.0, 1.0))
    assert mat.emissive_strength == 1.0


def test_a_node_graph_with_exponentially_many_paths_is_refused_at_once(tmp_path, valid):
    """Each node the child twice of the one before: 2^40 paths from the root if walked naively."""
    doc = copy.deepcopy(valid)
    doc["nodes"] = [{"children": [i + 1, i + 1]} for i in range(40)] + [{"mesh": 0}]
    doc["scenes"][0]["nodes"] = [0]
    p = tmp_path / "paths.gltf"
    p.write_text(json.dumps(doc))
    with pytest.raises(NormalkitError, match="already has a parent"):
        load_scene(p)
