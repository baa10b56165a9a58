import base64

import numpy as np
import pygltflib
import pytest

from normalkit.errors import NormalkitError
from normalkit.io import load_scene, write_gltf
from normalkit.mesh import plane, uv_sphere
from normalkit.scene import Instance, Material, Scene
from normalkit.tangents import compute_tangents

from .conftest import angle_deg


def handmade_gltf(tmp_path, *, uri_for_buffer=None, sparse=True):
    """A glTF whose accessors are strided, normalised and sparse, built byte by byte."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    nrm = np.tile(np.float32([0, 0, 1]), (4, 1))
    inter = np.concatenate([pos, nrm], axis=1).tobytes()  # interleaved: stride 24
    uv16 = np.array([[0, 65535], [65535, 65535], [65535, 0], [0, 0]], np.uint16).tobytes()  # normalised
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16).tobytes()
    sp_idx = np.array([2], np.uint16).tobytes() + b"\0\0"
    sp_val = np.array([[1, 1, 0.5]], np.float32).tobytes()  # sparse: vertex 2 moves up in z
    data = inter + uv16 + idx + sp_idx + sp_val
    o_uv, o_idx = len(inter), len(inter) + len(uv16)
    o_si, o_sv = o_idx + len(idx), o_idx + len(idx) + len(sp_idx)
    views = [pygltflib.BufferView(buffer=0, byteOffset=0, byteLength=len(inter), byteStride=24),
             pygltflib.BufferView(buffer=0, byteOffset=o_uv, byteLength=len(uv16)),
             pygltflib.BufferView(buffer=0, byteOffset=o_idx, byteLength=len(idx)),
             pygltflib.BufferView(buffer=0, byteOffset=o_si, byteLength=len(sp_idx)),
             pygltflib.BufferView(buffer=0, byteOffset=o_sv, byteLength=len(sp_val))]
    pos_acc = pygltflib.Accessor(bufferView=0, componentType=5126, count=4, type="VEC3", min=[0, 0, 0], max=[1, 1, 1])
    if sparse:
        pos_acc.sparse = pygltflib.Sparse(count=1,
                                          indices=pygltflib.AccessorSparseIndices(bufferView=3, componentType=5123),
                                          values=pygltflib.AccessorSparseValues(bufferView=4))
    accs = [pos_acc, pygltflib.Accessor(bufferView=0, byteOffset=12, componentType=5126, count=4, type="VEC3"),
            pygltflib.Accessor(bufferView=1, componentType=5123, normalized=True, count=4, type="VEC2"),
            pygltflib.Accessor(bufferView=2, componentType=5123, count=6, type="SCALAR")]
    uri = uri_for_buffer or "data:application/octet-stream;base64," + base64.b64encode(data).decode()
    doc = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0"), scene=0, scenes=[pygltflib.Scene(nodes=[0])],
        nodes=[pygltflib.Node(mesh=0, translation=[5, 0, 0], scale=[2, 2, 2])],
        meshes=[pygltflib.Mesh(primitives=[pygltflib.Primitive(
            attributes=pygltflib.Attributes(POSITION=0, NORMAL=1, TEXCOORD_0=2), indices=3, material=0)])],
        materials=[pygltflib.Material(doubleSided=True, normalTexture=None)],
        accessors=accs, bufferViews=views, buffers=[pygltflib.Buffer(byteLength=len(data), uri=uri)])
    path = tmp_path / "hand.gltf"
    path.write_text(doc.to_json())
    return path, data


def test_strided_normalised_and_sparse_accessors(tmp_path):
    path, _ = handmade_gltf(tmp_path)
    scene = load_scene(path)
    m = scene.instances[0].mesh
    assert np.allclose(m.positions, [[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0]])  # sparse applied
    assert np.allclose(m.normals, [0, 0, 1])  # strided view, offset 12
    assert np.allclose(m.uvs[0], [[0, 1], [1, 1], [1, 0], [0, 0]])  # normalised uint16
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert np.allclose(scene.instances[0].world, [[2, 0, 0, 5], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]])
    assert scene.materials[0].double_sided


def test_uri_leaving_the_asset_folder_is_refused(tmp_path):
    for uri in ("../secret.bin", "/etc/passwd", "http://example.invalid/x.bin"):
        path, _ = handmade_gltf(tmp_path, uri_for_buffer=uri)
        with pytest.raises(NormalkitError, match="leaves the asset's folder"):
            load_scene(path)


def test_external_buffer_beside_the_asset_is_read(tmp_path):
    path, data = handmade_gltf(tmp_path, uri_for_buffer="hand.bin")
    (tmp_path / "hand.bin").write_bytes(data)
    assert len(load_scene(path).instances[0].mesh.positions) == 4


def test_buffer_shorter_than_its_accessors(tmp_path):
    path, data = handmade_gltf(tmp_path, uri_for_buffer="hand.bin")
    (tmp_path / "hand.bin").write_bytes(data[:40])
    with pytest.raises(NormalkitError, match="buffers\\[0\\] holds 40 bytes"):
        load_scene(path)


def test_truncated_and_bogus_glb(tmp_path, asset):
    blob = (asset("NormalTangentMirrorTest.glb")).read_bytes()
    cut = tmp_path / "cut.glb"
    cut.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(NormalkitError, match="truncated GLB"):
        load_scene(cut)
    bogus = tmp_path / "bogus.glb"
    bogus.write_bytes(b"not a glb at all, certainly")
    with pytest.raises(NormalkitError, match="bad header"):
        load_scene(bogus)
    empty = tmp_path / "empty.glb"
    empty.write_bytes(b"")
    with pytest.raises(NormalkitError, match="empty"):
        load_scene(empty)


def test_assets_materials(asset):
    sofa = load_scene(asset("GlamVelvetSofa.glb"))
    scales = sorted({m.normal_texture.scale for m in sofa.materials if m.normal_texture})
    assert 0.75 in scales
    assert any(m.normal_texture.uv_scale != (1.0, 1.0) for m in sofa.materials if m.normal_texture)
    chair = load_scene(asset("SheenChair.glb"))
    assert np.allclose([m.normal_texture.scale for m in chair.materials if m.normal_texture], 0.6)
    helmet = load_scene(asset("DamagedHelmet.glb"))
    assert sum(len(i.mesh.positions) for i in helmet.instances) == 14556
    assert all(i.mesh.tangents is None for i in helmet.instances)
    head = helmet.images[helmet.materials[0].normal_texture.image].data[:3]
    assert head in (b"\x89PN", b"\xff\xd8\xff")  # an encoded PNG or JPEG, as embedded


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_written_gltf_keeps_everything_and_adds_tangent(tmp_path, asset, gltf_validator, suffix):
    scene = load_scene(asset("DamagedHelmet.glb"))
    for inst in scene.instances:
        inst.mesh, _ = compute_tangents(inst.mesh)
    out = write_gltf(tmp_path / f"helmet{suffix}", scene)
    report = gltf_validator(out)
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"][:5]
    back = load_scene(out)
    a, b = scene.instances[0].mesh, back.instances[0].mesh
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.tangents, b.tangents)
    assert set(np.unique(b.tangents[:, 3])) <= {-1.0, 1.0}
    assert len(back.materials) == len(scene.materials) and len(back.images) == len(scene.images)
    assert back.materials[0].normal_texture is not None
    assert [im.data for im in back.images] == [im.data for im in scene.images]


def test_scene_made_here_writes_a_valid_file(tmp_path, gltf_validator):
    m, _ = compute_tangents(uv_sphere(8, 16))
    world = np.eye(4)
    world[:3, 3] = (1, 2, 3)
    scene = Scene(instances=[Instance(m.with_(material=0), world)], materials=[Material(name="rock")])
    out = write_gltf(tmp_path / "s.glb", scene)
    assert gltf_validator(out)["errors"] == 0
    back = load_scene(out)
    assert np.allclose(back.instances[0].world, world)
    assert angle_deg(back.instances[0].mesh.tangents[:, :3], m.tangents[:, :3]).max() < 1e-4


def test_refuses_to_overwrite_and_leaves_nothing_on_error(tmp_path):
    m = plane()
    scene = Scene(instances=[Instance(m, np.eye(4))])
    out = write_gltf(tmp_path / "p.glb", scene)
    with pytest.raises(NormalkitError, match="already exists"):
        write_gltf(out, scene)
    with pytest.raises(NormalkitError, match=".glb or .gltf"):
        write_gltf(tmp_path / "p.obj", scene)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.glb"]


def test_obj_keeps_file_normals_flips_v_and_triangulates_polygons(tmp_path):
    obj = tmp_path / "q.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nvn 0.6 0 0.8\n"
                   "f 1/1/1 2/2/2 3/3/1 4/4/1\n")
    m = load_scene(obj).instances[0].mesh
    assert len(m.faces) == 2  # the quad, triangulated
    assert np.allclose(m.normals[1], [0.6, 0, 0.8])  # the file's own normal, not recomputed
    assert np.allclose(m.uvs[0][2], [1, 0])  # OBJ v = 1 (image top) becomes glTF v = 0
    bare = tmp_path / "bare.obj"
    bare.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    assert load_scene(bare).instances[0].mesh.normals is None  # missing: left to compute_tangents to fill


def test_ply_and_bad_mesh_files(tmp_path):
    import trimesh

    trimesh.creation.box().export(tmp_path / "b.ply")
    m = load_scene(tmp_path / "b.ply").instances[0].mesh
    assert len(m.faces) == 12 and m.uvs == []
    with pytest.raises(NormalkitError, match="tangents need texture coordinates"):
        compute_tangents(m)
    (tmp_path / "e.obj").write_text("")
    with pytest.raises(NormalkitError, match="empty"):
        load_scene(tmp_path / "e.obj")
    (tmp_path / "v.obj").write_text("v 0 0 0\nv 1 0 0\n")
    with pytest.raises(NormalkitError, match="no triangles|no meshes"):
        load_scene(tmp_path / "v.obj")
    (tmp_path / "x.stl2").write_text("solid")
    with pytest.raises(NormalkitError, match="unsupported mesh suffix"):
        load_scene(tmp_path / "x.stl2")

