"""FBX through ufbx (normalkit.io.fbx), against files Blender 3.4 wrote and the data Blender itself held when it
wrote them (tests/tools/blender_fbx.py made tests/assets/fbx/), against the glTF they came from, and hand-written
ASCII files for units and axes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from normalkit.io import load_scene

from .model_helpers import ASSETS, angles, assert_bakes_as_the_gltf_pair, assert_renders_as_the_gltf, world_mesh
from .test_cli import run

pytest.importorskip("ufbx")
FBX = ASSETS / "fbx"


def test_a_blender_fbx_reads_as_blender_held_it_and_as_the_gltf_it_came_from():
    fbx = world_mesh(load_scene(FBX / "NormalTangentMirrorTest.fbx"))
    gltf = world_mesh(load_scene(ASSETS / "gltf" / "NormalTangentMirrorTest.glb"))
    blender = np.load(FBX / "NormalTangentMirrorTest.blender.npz")
    corners = fbx.faces.reshape(-1)  # Blender's polygons are triangles here: its loops in our corner order
    assert np.abs(fbx.positions[corners] - blender["position"]).max() < 1e-5
    assert np.abs(fbx.uvs[0][corners] - blender["uv"]).max() < 1e-6
    assert angles(fbx.normals[corners], blender["normal"]).max() < 0.01
    assert angles(fbx.tangents[corners, :3], blender["tangent"]).max() < 0.01  # the tangents Blender wrote
    assert np.array_equal(fbx.tangents[corners, 3], blender["sign"])
    # and the glTF's own: positions, UVs, normals, TANGENT with its mirrored (w = -1) islands
    g = gltf.faces.reshape(-1)
    assert np.abs(fbx.positions[corners] - gltf.positions[g]).max() < 1e-5
    assert np.abs(fbx.uvs[0][corners] - gltf.uvs[0][g]).max() < 1e-6
    assert angles(fbx.normals[corners], gltf.normals[g]).max() < 0.01
    assert angles(fbx.tangents[corners, :3], gltf.tangents[g, :3]).max() < 0.01
    assert np.array_equal(fbx.tangents[corners, 3], gltf.tangents[g, 3]) and (gltf.tangents[g, 3] < 0).sum() > 80


@pytest.fixture(scope="module")
def blender_export(tmp_path_factory):
    """``blender_export(GLB)``: (FBX, NPZ) that Blender writes for a model now (tests/tools/blender_fbx.py), for
    the shared models whose licence keeps them out of the repository (DamagedHelmet is CC BY-NC)."""
    import shutil
    import subprocess

    blender = shutil.which("blender")
    tool = Path(__file__).parent / "tools" / "blender_fbx.py"

    def export(glb: Path) -> tuple[Path, Path]:
        if blender is None:
            pytest.skip("Blender is not installed (make sysdeps installs Debian's)")
        out = tmp_path_factory.mktemp("blender")
        fbx, npz = out / (glb.stem + ".fbx"), out / (glb.stem + ".blender.npz")
        res = subprocess.run([blender, "-b", "--factory-startup", "--python", str(tool), "--", str(glb), str(fbx),
                              str(npz)], capture_output=True, text=True, timeout=300)
        assert res.returncode == 0 and fbx.is_file() and npz.is_file(), res.stdout[-2000:] + res.stderr[-2000:]
        return fbx, npz

    return export


def test_blenders_damaged_helmet_fbx_reads_and_renders_as_its_gltf(asset, renderer, blender_export):
    """DamagedHelmet through Blender's FBX exporter (tests/tools/blender_fbx.py): the corners as Blender held
    them, the glTF's positions and UVs, its images byte for byte (base colour, normal map, emission), and the
    render of the glTF. Blender keeps custom normals in a compressed form (its normals are up to 0.44 degrees
    from the glTF's), and its exporter wrote 6 of the 46,356 corners' tangents differently from its own
    calc_tangents (where normalkit's MikkTSpace agrees with calc_tangents): both are what the file holds."""
    import hashlib

    gltf_path = asset("DamagedHelmet.glb")
    fbx_path, npz_path = blender_export(gltf_path)
    scene = load_scene(fbx_path)
    fbx, gltf = world_mesh(scene), world_mesh(load_scene(gltf_path))
    blender = np.load(npz_path)
    corners, g = fbx.faces.reshape(-1), gltf.faces.reshape(-1)
    assert len(corners) == len(blender["sign"]) == len(g) == 46356
    assert np.abs(fbx.positions[corners] - blender["position"]).max() < 1e-5
    assert np.abs(fbx.positions[corners] - gltf.positions[g]).max() < 1e-5
    assert np.abs(fbx.uvs[0][corners] - gltf.uvs[0][g]).max() < 1e-6
    assert angles(fbx.normals[corners], blender["normal"]).max() < 0.01
    assert angles(fbx.normals[corners], gltf.normals[g]).max() < 0.5
    off = angles(fbx.tangents[corners, :3], blender["tangent"]) > 0.01
    assert off.sum() <= 6 and np.array_equal(fbx.tangents[corners, 3], blender["sign"])
    mat = scene.materials[fbx.material]
    digest = {k: hashlib.sha256(scene.images[getattr(mat, k).image].data).hexdigest()
              for k in ("base_color_texture", "normal_texture", "emissive_texture")}
    g_scene = load_scene(gltf_path)
    g_mat = g_scene.materials[0]
    assert digest == {k: hashlib.sha256(g_scene.images[getattr(g_mat, k).image].data).hexdigest() for k in digest}
    assert mat.emissive == (1.0, 1.0, 1.0) and mat.emissive_strength == 1.0
    # what the FBX carries (base colour, normal map, emission; Blender writes no metallic-roughness or
    # occlusion texture) lit alike
    assert_renders_as_the_gltf(renderer, fbx_path, gltf_path, eye=(0.0, 0.3, 3.2), p99=3)


def test_info_and_tangents_read_fbx(tmp_path):
    import json

    code, text, err = run("info", str(FBX / "NormalTangentMirrorTest.fbx"), "--json")
    assert code == 0, err
    info = json.loads(text)
    prim = info["primitives"][0]
    assert "TANGENT" in prim["attributes"] and prim["has_tangents"] and info["materials"][0]["normal_map"] is not None
    out = tmp_path / "t.glb"
    code, text, err = run("tangents", str(FBX / "rock_low.fbx"), "-o", str(out))
    assert code == 0, err
    t = world_mesh(load_scene(out))
    blender = np.load(FBX / "rock_low.blender.npz")
    # normalkit's MikkTSpace on the FBX's mesh against Blender's on its own: the same algorithm, one answer
    assert np.median(angles(t.tangents[t.faces.reshape(-1), :3], blender["tangent"])) < 0.01


def test_the_fbx_renders_as_its_gltf(renderer):
    assert_renders_as_the_gltf(renderer, FBX / "NormalTangentMirrorTest.fbx")


def test_a_bake_from_an_fbx_pair_is_the_bake_from_its_gltf_pair(tmp_path):
    pytest.importorskip("embreex")
    assert_bakes_as_the_gltf_pair(tmp_path, FBX / "rock_high.fbx", FBX / "rock_low.fbx")


ASCII = """; FBX 7.4.0 project file
FBXHeaderExtension:  {{
\tFBXHeaderVersion: 1003
\tFBXVersion: 7400
}}
GlobalSettings:  {{
\tVersion: 1000
\tProperties70:  {{
\t\tP: "UpAxis", "int", "Integer", "",{up}
\t\tP: "UpAxisSign", "int", "Integer", "",1
\t\tP: "FrontAxis", "int", "Integer", "",{front}
\t\tP: "FrontAxisSign", "int", "Integer", "",{front_sign}
\t\tP: "CoordAxis", "int", "Integer", "",0
\t\tP: "CoordAxisSign", "int", "Integer", "",1
\t\tP: "UnitScaleFactor", "double", "Number", "",{unit}
\t}}
}}
Objects:  {{
\tGeometry: 1000, "Geometry::quad", "Mesh" {{
\t\tVertices: *12 {{
\t\t\ta: 0,0,0,1,0,0,1,1,0,0,1,0
\t\t}}
\t\tPolygonVertexIndex: *4 {{
\t\t\ta: 0,1,2,-4
\t\t}}
\t\tGeometryVersion: 124
\t\tLayerElementUV: 0 {{
\t\t\tVersion: 101
\t\t\tName: "UVMap"
\t\t\tMappingInformationType: "ByPolygonVertex"
\t\t\tReferenceInformationType: "IndexToDirect"
\t\t\tUV: *8 {{
\t\t\t\ta: 0,0,1,0,1,1,0,0.25
\t\t\t}}
\t\t\tUVIndex: *4 {{
\t\t\t\ta: 0,1,2,3
\t\t\t}}
\t\t}}
\t\tLayer: 0 {{
\t\t\tVersion: 100
\t\t\tLayerElement:  {{
\t\t\t\tType: "LayerElementUV"
\t\t\t\tTypedIndex: 0
\t\t\t}}
\t\t}}
\t}}
\tModel: 2000, "Model::quad_low", "Mesh" {{
\t\tVersion: 232
\t}}
}}
Connections:  {{
\tC: "OO",2000,0
\tC: "OO",1000,2000
}}
"""


def test_ascii_fbx_units_and_axes_become_gltfs(tmp_path):
    """A quad in an ASCII FBX: centimetres become metres; a Z-up file's up becomes +Y, right stays +X and the
    frame stays right-handed; the quad is fanned into two triangles; v is flipped."""
    p = tmp_path / "quad.fbx"
    p.write_text(ASCII.format(up=1, front=2, front_sign=1, unit=100))  # UnitScaleFactor 100: metres
    m = world_mesh(load_scene(p))
    assert len(m.faces) == 2  # the quad, fanned
    assert np.allclose(np.sort(m.positions, axis=0)[-1], [1, 1, 0])  # metres already: 1 unit = 1 m
    inst = load_scene(p).instances[0]
    assert inst.name == "quad_low"
    q = tmp_path / "quad_cm.fbx"
    q.write_text(ASCII.format(up=1, front=2, front_sign=1, unit=1))  # UnitScaleFactor 1: centimetres
    assert np.allclose(world_mesh(load_scene(q)).positions.max(axis=0), [0.01, 0.01, 0])
    uv = world_mesh(load_scene(p)).uvs[0]
    assert np.allclose(np.sort(uv[:, 1]), [0.0, 0.75, 1.0, 1.0])  # v = 0, 0, 1, 0.25 in the file: v' = 1 - v
    z = tmp_path / "quad_zup.fbx"
    z.write_text(ASCII.format(up=2, front=1, front_sign=-1, unit=100))
    zm = world_mesh(load_scene(z))
    # the file's (0, 1, 0) lies along its front axis, not up: in glTF it stays in the ground plane (y = 0)
    assert np.allclose(zm.positions[:, 1], 0, atol=1e-6) and np.allclose(zm.positions[:, 0].max(), 1)
    n = np.cross(*(zm.positions[zm.faces[0, 1:]] - zm.positions[zm.faces[0, 0]]))
    assert abs(n[1]) > 0.9  # the quad faces the file's up, +Y in glTF


def test_broken_fbx_files_are_refused_with_one_line(tmp_path):
    whole = (FBX / "rock_low.fbx").read_bytes()
    cases = {"truncated.fbx": whole[: len(whole) // 2], "garbage.fbx": b"Kaydara FBX Binary  \x00" + bytes(200),
             "empty.fbx": b"", "text.fbx": b"this is not an fbx file\n" * 20}
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        out = tmp_path / f"{name}.glb"
        code, _, err = run("tangents", str(p), "-o", str(out))
        assert code == 2 and name in err and len(err.strip().splitlines()) == 1, (name, err)
        assert not out.exists()


def test_info_says_which_convention_the_models_normal_map_looks(tmp_path):
    """FBX does not record the green convention: info says what the referenced map looks like (the detector of
    normalkit check), here the Khronos asset's OpenGL map, and DirectX for the same map with green flipped."""
    import json

    code, text, err = run("info", str(FBX / "NormalTangentMirrorTest.fbx"), "--json")
    assert code == 0, err
    assert json.loads(text)["materials"][0]["normal_map"]["convention"]["looks"] == "opengl"
    from normalkit.io import decode_image_bytes, write_gltf

    scene = load_scene(FBX / "NormalTangentMirrorTest.fbx")
    im = scene.images[scene.materials[0].normal_texture.image]
    px = decode_image_bytes(im.data)[..., :3].copy()
    px[..., 1] = 255 - px[..., 1]
    im.pixels, im.data = px, b""
    write_gltf(tmp_path / "dx.glb", scene)
    code, text, err = run("info", str(tmp_path / "dx.glb"), "--json")
    assert code == 0, err
    assert json.loads(text)["materials"][0]["normal_map"]["convention"]["looks"] == "directx"


def test_the_studio_takes_an_fbx_model(tmp_path):
    pytest.importorskip("fastapi")
    from fastapi.testclient import TestClient

    from normalkit.web.app import create_app
    from normalkit.web.session import Session

    session = Session(builtins=False)
    with TestClient(create_app(session, host="127.0.0.1", port=8765), base_url="http://127.0.0.1:8765",
                    headers={"X-Normalkit-Token": session.token}) as c:
        for path in (FBX / "NormalTangentMirrorTest.fbx", ASSETS / "usd" / "NormalTangentMirrorTest.usdz"):
            r = c.post("/api/mesh", params={"name": path.name}, content=path.read_bytes())
            assert r.status_code == 200, r.text
            got = r.json()
            assert got["triangles"] == 5240 and got["tangents"] == ("file" if path.suffix == ".fbx" else "mikktspace")
        r = c.post("/api/mesh", params={"name": "broken.fbx"}, content=b"Kaydara FBX Binary  \x00" + bytes(64))
        assert r.status_code == 400 and "broken.fbx" in r.json()["error"] and "/tmp" not in r.json()["error"]
    session.close()
