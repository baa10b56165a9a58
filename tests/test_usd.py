"""USD through usd-core (normalkit.io.usd): files three.js's USDZExporter wrote from the glTF assets
(tests/tools/three_usdz.py made tests/assets/usd/), read against the glTF they came from; USD written by
`normalkit tangents` read back; hand-written layers for axes, units, primvar interpolation and layers that
leave the model's folder."""

from __future__ import annotations

import numpy as np
import pytest

from normalkit.io import load_scene

from .model_helpers import ASSETS, angles, assert_bakes_as_the_gltf_pair, assert_renders_as_the_gltf, world_mesh
from .test_cli import run

pytest.importorskip("pxr")
USD = ASSETS / "usd"


def test_a_threejs_usdz_reads_as_the_gltf_it_came_from():
    from normalkit.tangents import compute_tangents

    scene = load_scene(USD / "NormalTangentMirrorTest.usdz")
    usd = world_mesh(scene)
    gltf = world_mesh(load_scene(ASSETS / "gltf" / "NormalTangentMirrorTest.glb"))
    a, b = usd.faces.reshape(-1), gltf.faces.reshape(-1)
    assert np.abs(usd.positions[a] - gltf.positions[b]).max() < 1e-5
    assert np.abs(usd.uvs[0][a] - gltf.uvs[0][b]).max() < 1e-6  # st's v up, read as glTF's v down
    assert angles(usd.normals[a], gltf.normals[b]).max() < 0.01
    mat = scene.materials[usd.material]
    assert mat.normal_texture is not None and mat.normal_texture.texcoord == 0 and mat.base_color_texture is not None
    # no tangents in the file: MikkTSpace, the same as on the glTF's mesh
    t_usd, _ = compute_tangents(usd)
    t_gltf, _ = compute_tangents(gltf.with_(tangents=None))
    ta, tb = t_usd.tangents[t_usd.faces.reshape(-1)], t_gltf.tangents[t_gltf.faces.reshape(-1)]
    # the same algorithm on the same data, but for float rounding in the positions three.js wrote (5e-7)
    assert np.median(angles(ta[:, :3], tb[:, :3])) < 1e-3 and angles(ta[:, :3], tb[:, :3]).max() < 0.05
    assert np.array_equal(ta[:, 3], tb[:, 3])


def test_tangents_writes_usd_that_reads_back(tmp_path):
    from pxr import Usd, UsdGeom

    gltf = world_mesh(load_scene(ASSETS / "gltf" / "NormalTangentMirrorTest.glb"))
    for suffix in (".usda", ".usdc"):
        out = tmp_path / f"t_{suffix[1:]}{suffix}"
        code, text, err = run("tangents", str(ASSETS / "gltf" / "NormalTangentMirrorTest.glb"), "-o", str(out))
        assert code == 0, err
        stage = Usd.Stage.Open(str(out))
        assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
        mesh = next(UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
        assert mesh.GetSubdivisionSchemeAttr().Get() == "none"
        assert UsdGeom.PrimvarsAPI(mesh).GetPrimvar("tangents").GetTypeName() == "float4[]"
        back = world_mesh(load_scene(out))
        a, b = back.faces.reshape(-1), gltf.faces.reshape(-1)
        assert np.abs(back.positions[a] - gltf.positions[b]).max() < 1e-5
        assert np.abs(back.uvs[0][a] - gltf.uvs[0][b]).max() < 1e-6
        assert back.tangents is not None and np.array_equal(back.tangents[a, 3], gltf.tangents[b, 3])
        assert angles(back.tangents[a, :3], gltf.tangents[b, :3]).max() < 0.05  # MikkTSpace vs the file's: 0.03
    code, _, err = run("tangents", str(USD / "rock_low.usdz"), "-o", str(tmp_path / "t.fbx"))
    assert code == 2 and "-o" in err and not (tmp_path / "t.fbx").exists()  # FBX is read, not written


QUAD = """#usda 1.0
(
    upAxis = "{up}"
    metersPerUnit = {mpu}
)
def Mesh "quad"
{{
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    uniform token orientation = "{orientation}"
    uniform token subdivisionScheme = "none"
    texCoord2f[] primvars:st = [(0, 0), (1, 1), (0, 0.25)] (interpolation = "faceVarying")
    int[] primvars:st:indices = [0, 0, 1, 2]
}}
"""


def test_hand_written_usd_axes_units_interpolation_and_orientation(tmp_path):
    p = tmp_path / "quad.usda"
    p.write_text(QUAD.format(up="Y", mpu=0.01, orientation="rightHanded"))
    m = world_mesh(load_scene(p))
    assert len(m.faces) == 2 and np.allclose(m.positions.max(axis=0), [0.01, 0.01, 0])  # centimetres
    assert np.allclose(np.sort(m.uvs[0][:, 1]), [0.0, 0.75, 1.0, 1.0])  # faceVarying, indexed, v = 1 - v
    n = np.cross(*(m.positions[m.faces[0, 1:]] - m.positions[m.faces[0, 0]]))
    assert n[2] > 0  # counter-clockwise seen from +Z
    left = tmp_path / "left.usda"
    left.write_text(QUAD.format(up="Y", mpu=1, orientation="leftHanded"))
    ml = world_mesh(load_scene(left))
    assert np.cross(*(ml.positions[ml.faces[0, 1:]] - ml.positions[ml.faces[0, 0]]))[2] < 0  # wound the other way
    z = tmp_path / "zup.usda"
    z.write_text(QUAD.format(up="Z", mpu=1, orientation="rightHanded"))
    mz = world_mesh(load_scene(z))
    assert np.allclose(mz.positions[:, 1], 0, atol=1e-6)  # the file's ground plane (z = 0) is glTF's y = 0
    nz = np.cross(*(mz.positions[mz.faces[0, 1:]] - mz.positions[mz.faces[0, 0]]))
    assert nz[1] > 0  # the quad faced the file's up (+Z): it faces +Y


def test_layers_and_textures_outside_the_folder_are_refused(tmp_path):
    inner = tmp_path / "model"
    inner.mkdir()
    (tmp_path / "secret.usda").write_text(QUAD.format(up="Y", mpu=1, orientation="rightHanded"))
    p = inner / "scene.usda"
    p.write_text('#usda 1.0\n(\n    subLayers = [@../secret.usda@]\n)\n')
    code, _, err = run("info", str(p))
    assert code == 2 and "outside the model's folder" in err and len(err.strip().splitlines()) == 1
    q = inner / "ref.usda"
    q.write_text('#usda 1.0\ndef "x" (references = @../secret.usda@) {}\n')
    code, _, err = run("info", str(q))
    assert code == 2 and "outside" in err


def test_the_usdz_renders_as_its_gltf(renderer):
    assert_renders_as_the_gltf(renderer, USD / "NormalTangentMirrorTest.usdz")  # three.js wrote no tangents


def test_a_bake_from_a_usdz_pair_is_the_bake_from_its_gltf_pair(tmp_path):
    pytest.importorskip("embreex")
    assert_bakes_as_the_gltf_pair(tmp_path, USD / "rock_high.usdz", USD / "rock_low.usdz")


MESH_OF_TYPES = """#usda 1.0
def Mesh "q"
{{
    int[] faceVertexCounts = [3]
    {indices} faceVertexIndices = [0, 1, 2]
    {points} points = [{values}]
}}
"""


def test_broken_usd_files_are_refused_with_one_line(tmp_path):
    whole = (USD / "rock_low.usdz").read_bytes()
    cases = {"truncated.usdz": whole[: len(whole) // 2], "garbage.usdc": b"PXR-USDC" + bytes(100), "empty.usda": b"",
             "text.usda": b"#usda 1.0\ndef Mesh \"m\" { int[] faceVertexCounts = [3]\n",
             # attributes of a type USD does not know, or of strings (found by the fuzz suite's random run)
             "unregistered.usda": MESH_OF_TYPES.format(indices="inx[]", points="point3f[]",
                                                       values="(0, 0, 0), (1, 0, 0), (0, 1, 0)").encode(),
             "strings.usda": MESH_OF_TYPES.format(indices="int[]", points="string[]", values='"a", "b", "c"').encode()}
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        code, _, err = run("info", str(p))
        assert code == 2 and name in err and len(err.strip().splitlines()) == 1, (name, err)


def test_usd_written_with_its_textures_renders_as_the_gltf(renderer, tmp_path):
    """`tangents -o x.usdz` packs the textures (UsdUtils); `-o x.usda` writes them beside it in x_textures/:
    both read back with their maps and render as the glTF they came from."""
    src = ASSETS / "gltf" / "NormalTangentMirrorTest.glb"
    for name in ("t.usdz", "t.usda"):
        out = tmp_path / name
        code, _, err = run("tangents", str(src), "-o", str(out))
        assert code == 0, err
        assert_renders_as_the_gltf(renderer, out)
    # its metallic-roughness and occlusion share image0, written once
    assert sorted(p.name for p in (tmp_path / "t_textures").iterdir()) == ["image0.png", "image1.png", "image2.png"]
    assert not list(tmp_path.glob(".t.*"))  # no temporary left
    code, _, err = run("tangents", str(src), "-o", str(tmp_path / "t.usda"))
    assert code == 2 and "exists" in err


MATERIAL = """#usda 1.0
def Mesh "quad" (prepend apiSchemas = ["MaterialBindingAPI"])
{{
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1)] (interpolation = "vertex")
    rel material:binding = </M>
}}
def Material "M"
{{
    token outputs:surface.connect = </M/S.outputs:surface>
    def Shader "S"
    {{
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:emissiveColor = (0.25, 0.5, 1)
        float inputs:roughness.connect = </M/A.outputs:{rough}>
        float inputs:metallic.connect = </M/B.outputs:{metal}>
        float inputs:occlusion.connect = </M/B.outputs:{occ}>
        token outputs:surface
    }}
    def Shader "A"
    {{
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @a.png@
        float4 inputs:scale = (0.5, 1, 1, 1)
        float outputs:r
        float outputs:g
    }}
    def Shader "B"
    {{
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @{b}@
        float outputs:r
        float outputs:g
        float outputs:b
    }}
}}
"""


def test_usd_float_textures_become_gltfs_metallic_roughness_and_occlusion(tmp_path):
    """UsdPreviewSurface reads roughness, metallic and occlusion from any channel of any file; glTF reads them
    from G, B (one image) and R: the channels are packed into new images, the texture's scale is the factor, and
    the values read are the ones the file's channels hold."""
    from normalkit.io import decode_image_bytes, write_image

    rng = np.random.default_rng(5)
    a, b = rng.integers(0, 256, (8, 8, 3), np.uint8), rng.integers(0, 256, (8, 8, 3), np.uint8)
    write_image(tmp_path / "a.png", a)
    write_image(tmp_path / "b.png", b)
    p = tmp_path / "m.usda"
    p.write_text(MATERIAL.format(rough="r", metal="g", occ="b", b="b.png"))
    scene = load_scene(p)
    mat = scene.materials[world_mesh(scene).material]
    assert mat.emissive == (0.25, 0.5, 1.0) and mat.emissive_texture is None
    assert mat.roughness == 0.5 and mat.metallic == 1.0  # A's scale on r, B's default scale
    mr = scene.images[mat.metallic_roughness_texture.image].pixels
    assert np.array_equal(mr[..., 1], a[..., 0]) and np.array_equal(mr[..., 2], b[..., 1])
    occ = scene.images[mat.occlusion_texture.image]
    occ = occ.pixels if occ.pixels is not None else decode_image_bytes(occ.data)
    assert np.array_equal(occ[..., 0], b[..., 2])
    # one file's G and B, as three.js writes them: that image as stored, nothing packed
    p.write_text(MATERIAL.format(rough="g", metal="b", occ="r", b="a.png").replace("(0.5, 1, 1, 1)", "(1, 1, 1, 1)"))
    scene = load_scene(p)
    mat = scene.materials[0]
    assert mat.metallic_roughness_texture.image == mat.occlusion_texture.image
    assert all(im.pixels is None for im in scene.images) and len(scene.images) == 1
    # textures of different sizes cannot share glTF's image: refused, naming the file
    write_image(tmp_path / "c.png", np.zeros((4, 4, 3), np.uint8))
    p.write_text(MATERIAL.format(rough="r", metal="g", occ="b", b="c.png"))
    code, _, err = run("info", str(p))
    assert code == 2 and str(p) in err and "differ in size" in err and len(err.strip().splitlines()) == 1


def test_threejs_damaged_helmet_usdz_reads_and_renders_as_its_gltf(asset, renderer, tmp_path):
    """DamagedHelmet written by three.js's USDZExporter now (tests/tools/three_usdz.py; the model's licence
    keeps it out of the repository): its geometry is the glTF's, its UsdPreviewSurface has all five maps (the
    roughness and metallic inputs read one file's G and B, glTF's image), and it renders as the glTF in PBR
    (three.js re-encodes the images as JPEG: within 1/255 on average)."""
    import subprocess
    import sys
    from pathlib import Path

    if not (Path(__file__).parents[1] / ".venv" / "npm" / "node_modules" / "three").is_dir():
        pytest.skip("three.js (npm) is not installed")
    pytest.importorskip("playwright")
    gltf_path = asset("DamagedHelmet.glb")
    out = tmp_path / "DamagedHelmet.usdz"
    res = subprocess.run([sys.executable, str(Path(__file__).parent / "tools" / "three_usdz.py"), str(gltf_path),
                          str(out)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and out.is_file(), res.stderr[-2000:]
    scene = load_scene(out)
    usd, gltf = world_mesh(scene), world_mesh(load_scene(gltf_path))
    a, b = usd.faces.reshape(-1), gltf.faces.reshape(-1)
    assert np.abs(usd.positions[a] - gltf.positions[b]).max() < 1e-5
    assert np.abs(usd.uvs[0][a] - gltf.uvs[0][b]).max() < 1e-6
    assert angles(usd.normals[a], gltf.normals[b]).max() < 0.01
    mat = scene.materials[usd.material]
    slots = ("base_color_texture", "normal_texture", "metallic_roughness_texture", "occlusion_texture",
             "emissive_texture")
    assert all(getattr(mat, s) is not None for s in slots) and all(im.pixels is None for im in scene.images)
    assert (mat.metallic, mat.roughness, mat.emissive) == (1.0, 1.0, (1.0, 1.0, 1.0))
    from normalkit.ops.rendering import load_render_scene
    from normalkit.render import Camera, RenderSettings

    settings = RenderSettings(size=(240, 240), camera=Camera(eye=(0.0, 0.3, 3.2)), shading="pbr", samples=1)
    x = renderer.render(load_render_scene(str(gltf_path), notes=[])[0], settings).pixels
    y = renderer.render(load_render_scene(str(out), notes=[])[0], settings).pixels
    both = (x[..., 3] > 0) & (y[..., 3] > 0)
    diff = np.abs(x[..., :3].astype(int) - y[..., :3].astype(int))[both]
    assert both.mean() > 0.3 and diff.mean() < 1.0 and np.percentile(diff, 99) <= 4, (diff.mean(), diff.max())


def test_usd_written_keeps_every_material_map_and_factor(tmp_path, renderer):
    """`write_usd` writes glTF's whole metallic-roughness material (base colour, emission, normal, occlusion,
    roughness and metalness, each with its factor as the texture's scale, occlusion's strength as scale and
    bias): read back, the same material, and the same PBR render as the scene written."""
    from normalkit.io.usd import write_usd
    from normalkit.mesh import uv_sphere
    from normalkit.ops.rendering import load_render_scene
    from normalkit.render import Camera, RenderSettings
    from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef
    from normalkit.tangents import compute_tangents

    rng = np.random.default_rng(3)
    images = [ImageData(b"", "image/png", f"i{i}", pixels=rng.integers(0, 256, (16, 16, 3), np.uint8))
              for i in range(5)]
    flat = np.zeros((16, 16, 3), np.uint8) + np.array([128, 128, 255], np.uint8)
    flat[::2, ::3] = (160, 110, 240)
    images[2].pixels = flat
    mat = Material(name="all", base_color=(0.5, 0.8, 1.0, 1.0), base_color_texture=TextureRef(0),
                   emissive=(0.2, 0.1, 0.05), emissive_strength=2.0, emissive_texture=TextureRef(1),
                   normal_texture=TextureRef(2, scale=0.5), occlusion_texture=TextureRef(3, scale=0.25),
                   metallic_roughness_texture=TextureRef(4), roughness=0.7, metallic=0.3)
    mesh, _ = compute_tangents(uv_sphere(16, 32).with_(material=0))
    scene = Scene(instances=[Instance(mesh, np.eye(4))], materials=[mat], images=images)
    out = write_usd(tmp_path / "m.usda", scene)
    back = load_scene(out)
    got = back.materials[0]
    assert np.allclose(got.base_color, mat.base_color) and np.allclose(got.emissive, (0.4, 0.2, 0.1))
    assert (got.roughness, got.metallic) == pytest.approx((0.7, 0.3))
    assert got.normal_texture.scale == pytest.approx(0.5) and got.occlusion_texture.scale == pytest.approx(0.25)
    assert got.metallic_roughness_texture is not None and got.emissive_texture is not None
    from normalkit.io import decode_image_bytes

    for k, i in (("base_color_texture", 0), ("occlusion_texture", 3), ("metallic_roughness_texture", 4)):
        data = back.images[getattr(got, k).image]
        px = data.pixels if data.pixels is not None else decode_image_bytes(data.data)
        assert np.array_equal(px[..., :3], images[i].pixels), k
    write_gltf_scene = tmp_path / "m.glb"
    from normalkit.io import write_gltf

    write_gltf(write_gltf_scene, scene)
    settings = RenderSettings(size=(160, 160), camera=Camera(eye=(0.0, 0.5, 3.0)), shading="pbr", samples=1)
    a = renderer.render(load_render_scene(str(write_gltf_scene), notes=[])[0], settings).pixels
    b = renderer.render(load_render_scene(str(out), notes=[])[0], settings).pixels
    diff = np.abs(a[..., :3].astype(int) - b[..., :3].astype(int))[(a[..., 3] > 0) & (b[..., 3] > 0)]
    assert diff.mean() < 0.5 and diff.max() <= 2, (diff.mean(), diff.max())
