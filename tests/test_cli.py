import io
import json

import numpy as np
import pytest
from PIL import Image as PILImage

from normalkit.cli import main
from normalkit.io import read_normal_map, write_image

from .conftest import periodic_height


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture
def height_png(tmp_path):
    return write_image(tmp_path / "h.png", np.round(periodic_height(64) * 255).astype(np.uint8))


def test_generate_then_check(tmp_path, height_png):
    out = tmp_path / "n.png"
    code, _, err = run("generate", str(height_png), "-o", str(out), "--strength", "8")
    assert code == 0, err
    img = np.asarray(PILImage.open(out))
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8
    code, text, _ = run("check", str(out), "--json")
    report = json.loads(text)
    assert code == 0
    for key in ("convention", "confidence", "unit_length", "z_nonpositive_fraction", "tileable", "valid"):
        assert key in report
    assert report["convention"] == "opengl" and report["valid"] and report["declared"] == "opengl"


def test_generate_directx_16_bit_and_float_outputs(tmp_path, height_png):
    assert run("generate", str(height_png), "-o", str(tmp_path / "d.png"), "--y", "directx", "--bits", "16",
               "--strength", "8")[0] == 0
    from normalkit.io import read_image

    assert read_image(tmp_path / "d.png").pixels.dtype == np.uint16
    code, text, _ = run("check", str(tmp_path / "d.png"), "--json")
    assert json.loads(text)["convention"] == "directx"
    assert run("generate", str(height_png), "-o", str(tmp_path / "n.npy"), "--kernel", "scharr")[0] == 0
    a = np.load(tmp_path / "n.npy")
    assert a.shape == (64, 64, 3) and a.dtype == np.float32 and np.abs(a).max() <= 1


def test_all_generate_options_parse_and_run(tmp_path, height_png):
    code, _, err = run("generate", str(height_png), "-o", str(tmp_path / "o.png"), "--kernel", "sobel5",
                       "--blur", "1", "--detail", "medium", "--source", "r", "--invert", "--dequantize",
                       "--edges", "clamp", "--min-z", "0.5", "--dither", "--compression", "9")
    assert code == 0, err
    assert run("generate", str(height_png), "-o", str(tmp_path / "p.png"), "--scales", "1,0.5,0.25")[0] == 0


def test_convert_round_trip(tmp_path, height_png):
    n = tmp_path / "n.png"
    run("generate", str(height_png), "-o", str(n), "--strength", "8")
    d = tmp_path / "d.png"
    assert run("convert", str(n), "-o", str(d), "--to", "directx")[0] == 0
    a, b = np.asarray(PILImage.open(n)), np.asarray(PILImage.open(d))
    assert np.array_equal(a[..., [0, 2]], b[..., [0, 2]])
    assert np.abs(a[..., 1].astype(int) + b[..., 1].astype(int) - 255).max() <= 1
    assert run("convert", str(d), "-o", str(tmp_path / "back.png"), "--to", "opengl")[0] == 0
    assert np.abs(np.asarray(PILImage.open(tmp_path / "back.png")).astype(int) - a).max() <= 1


def test_blend_height_mips(tmp_path, height_png):
    n = tmp_path / "n.png"
    run("generate", str(height_png), "-o", str(n), "--strength", "8")
    assert run("blend", str(n), str(n), "-o", str(tmp_path / "b.png"), "--method", "whiteout")[0] == 0
    code, text, _ = run("height", str(n), "-o", str(tmp_path / "h2.png"))
    assert code == 0 and "round-trip error" in text
    code, text, _ = run("mips", str(n), "-o", str(tmp_path / "mips"), "--toksvig")
    assert code == 0
    assert len(list((tmp_path / "mips").glob("mip*.png"))) == 7  # 64 .. 1
    back, _ = read_normal_map(tmp_path / "mips" / "mip06_1x1.png")
    assert back.shape == (1, 1, 3)


def test_bad_input_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"nope")
    out = tmp_path / "out.png"
    code, _, err = run("generate", str(bad), "-o", str(out))
    assert code == 2 and "bad.png" in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.png"]


def test_existing_output_needs_force(tmp_path, height_png):
    out = tmp_path / "n.png"
    assert run("generate", str(height_png), "-o", str(out))[0] == 0
    before = out.read_bytes()
    code, _, err = run("generate", str(height_png), "-o", str(out), "--strength", "9")
    assert code == 2 and "already exists" in err and out.read_bytes() == before
    assert run("generate", str(height_png), "-o", str(out), "--strength", "9", "--force")[0] == 0
    assert out.read_bytes() != before
    # an input is never overwritten unless asked
    code, _, _ = run("generate", str(height_png), "-o", str(height_png))
    assert code == 2


def test_batch_goes_on_past_a_bad_file_and_exits_1(tmp_path, height_png):
    src = tmp_path / "in"
    src.mkdir()
    for i in range(3):
        write_image(src / f"h{i}.png", np.round(periodic_height(32, seed=i) * 255).astype(np.uint8))
    (src / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nxx")
    dst = tmp_path / "out"
    dst.mkdir()
    code, _, err = run("generate", str(src / "*.png"), "-o", str(dst))
    assert code == 1
    names = sorted(p.name for p in dst.iterdir() if p.name != ".normalkit-ledger.jsonl")
    assert names == ["h0_normal.png", "h1_normal.png", "h2_normal.png"]
    assert "1 of 4 job(s) failed" in err and "broken.png" in err


def test_usage_errors(tmp_path):
    assert run("generate")[0] == 2
    assert run("generate", "x.png", "-o", "y.png", "--kernel", "laplace")[0] == 2
    assert run("--version")[0] == 0


def test_demo_writes_contact_sheet(tmp_path):
    pytest.importorskip("moderngl")
    code, text, err = run("demo", "-o", str(tmp_path / "demo"), "--size", "64")
    assert code == 0, err
    index = (tmp_path / "demo" / "index.html").read_text()
    for name in ("sphere_flat_vs_mapped.png", "wall_map_vs_geometry.png", "wall_three_times_longer.png",
                 "cube_world_vs_tangent.png", "tbn_debug.png", "sphere_moving_light.gif", "bricks_normal.png"):
        assert name in index and (tmp_path / "demo" / name).stat().st_size > 1000
    assert "triangles" in index


def test_render_png_and_aov(tmp_path):
    pytest.importorskip("moderngl")
    png = tmp_path / "r.png"
    code, _, err = run("render", "cube", "-o", str(png), "--size", "64x48", "--light", "dir:1,0.3,0.2",
                       "--light", "point:2,2,2:3", "--normals", "world-space", "--samples", "2")
    assert code == 0, err
    assert np.asarray(PILImage.open(png)).shape == (48, 64, 4)
    npy = tmp_path / "n.npy"
    code, _, err = run("render", "brick-wall", "-o", str(npy), "--size", "40x40", "--aov", "normal",
                       "--camera", "0,0,3:0,0,0", "--ortho", "1.5")
    assert code == 0, err
    a = np.load(npy)
    assert a.shape == (40, 40, 3) and a.dtype == np.float32
    assert np.isnan(a[0, 0]).all() and np.allclose(np.linalg.norm(a[20, 20]), 1, atol=1e-5)  # NaN: nothing drawn


def test_render_mesh_file_computes_missing_tangents(tmp_path, asset, height_png):
    pytest.importorskip("moderngl")
    nmap = tmp_path / "n.png"
    run("generate", str(height_png), "-o", str(nmap), "--strength", "8")
    out = tmp_path / "render.png"
    code, _, err = run("render", str(asset("NormalTangentTest.glb")), "-o", str(out), "--size", "48x48",
                       "--normal-map", str(nmap), "--albedo", str(height_png), "--uv-scale", "2", "--fov", "30")
    assert code == 0, err
    assert "computed MikkTSpace tangents" in err and out.exists()


def test_render_bad_arguments(tmp_path):
    for argv, word in ((["cube", "-o", str(tmp_path / "x.png"), "--aov", "normal"], ".npy, .exr"),
                       (["cube", "-o", str(tmp_path / "x.png"), "--size", "big"], "--size"),
                       (["cube", "-o", str(tmp_path / "x.png"), "--light", "sun:1,2"], "--light"),
                       (["cube", "-o", str(tmp_path / "x.png"), "--camera", "1,2:3"], "--camera"),
                       (["teapot", "-o", str(tmp_path / "x.png")], "unsupported mesh suffix|teapot")):
        code, _, err = run("render", *argv)
        assert code == 2 and any(w in err for w in word.split("|")), (argv, err)
    assert list(tmp_path.iterdir()) == []


def test_tangents_and_info(tmp_path, asset):
    out = tmp_path / "t.glb"
    code, text, err = run("tangents", str(asset("NormalTangentTest.glb")), "-o", str(out), "--json")
    assert code == 0, err
    report = json.loads(text)
    for key in ("vertices_in", "vertices_out", "triangles", "degenerate_triangles", "negative_w_corners", "seconds"):
        assert key in report
    assert report["triangles"] == 7774
    code, text, _ = run("info", str(out), "--json")
    info = json.loads(text)
    assert code == 0 and info["primitives"][0]["has_tangents"] and "TANGENT" in info["primitives"][0]["attributes"]
    assert info["materials"][0]["normal_map"]["scale"] == 1.0
    code, text, _ = run("info", str(asset("GlamVelvetSofa.glb")))
    assert code == 0 and "scale 0.75" in text


def test_tangents_bad_input_writes_nothing(tmp_path):
    obj = tmp_path / "nouv.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, _, err = run("tangents", str(obj), "-o", str(tmp_path / "o.glb"))
    assert code == 2 and "tangents need texture coordinates" in err
    assert not (tmp_path / "o.glb").exists()
    code, _, err = run("tangents", str(tmp_path / "missing.glb"), "-o", str(tmp_path / "o.glb"))
    assert code == 2 and "no such file" in err


def test_tangents_from_obj_with_missing_normals_says_so(tmp_path):
    obj = tmp_path / "n.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
    code, text, err = run("tangents", str(obj), "-o", str(tmp_path / "n.gltf"), "--method", "lengyel")
    assert code == 0 and "normals were missing" in err
