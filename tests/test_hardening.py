"""What a new user meets: batches into folders, one-line errors with the right exit status, checks made
before work, nothing left behind on faults and signals, and honest notes instead of silent wrong results."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from normalkit.io import read_image, write_image, write_normal_map
from normalkit.io.png import encode_png

from .conftest import periodic_height
from .test_cli import run


def strict_json(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture
def textures(tmp_path):
    src = tmp_path / "textures"
    src.mkdir()
    for i in range(3):
        write_image(src / f"t{i:02d}.png", np.round(periodic_height(32, seed=i) * 255).astype(np.uint8))
    return src


def names(folder):
    """What a user sees in a folder (the batch's ledger is a dotfile)."""
    return sorted(p.name for p in folder.iterdir() if p.name != ".normalkit-ledger.jsonl")


def test_readme_batch_example_makes_the_folder(tmp_path, textures):
    out = tmp_path / "out"
    code, _, err = run("generate", str(textures / "*.png"), "-o", f"{out}/")
    assert code == 0, err
    assert names(out) == ["t00_normal.png", "t01_normal.png", "t02_normal.png"]
    # convert keeps the names: t00_normal.png stays t00_normal.png in the new folder
    code, _, err = run("convert", str(out / "*.png"), "-o", str(tmp_path / "dx"), "--to", "directx")
    assert code == 0, err
    assert names(tmp_path / "dx") == names(out)
    # a single input with a trailing slash is a folder too
    code, _, err = run("generate", str(textures / "t00.png"), "-o", f"{tmp_path / 'one'}/")
    assert code == 0 and (tmp_path / "one" / "t00_normal.png").exists(), err


def test_batch_failures_in_input_order_naming_each_path_once(tmp_path, textures):
    (textures / "a_bad.png").write_bytes(b"\x89PNG\r\n\x1a\nxx")
    (textures / "z_bad.png").write_bytes(b"junk")
    code, _, err = run("generate", str(textures / "*.png"), "-o", str(tmp_path / "out"))
    assert code == 1
    lines = [ln.strip() for ln in err.splitlines() if "_bad.png" in ln]
    assert [ln.split(":")[0].rsplit("/", 1)[-1] for ln in lines] == ["a_bad.png", "z_bad.png"]
    assert all(ln.count("_bad.png") == 1 for ln in lines)


def test_batch_checks_every_output_before_the_first_job(tmp_path, textures):
    out = tmp_path / "out"
    out.mkdir()
    (out / "t01_normal.png").write_bytes(b"keep")
    code, _, err = run("generate", str(textures / "*.png"), "-o", str(out))
    assert code == 2 and "t01_normal.png" in err and "--force" in err
    assert names(out) == ["t01_normal.png"]


def test_options_are_checked_where_parsed(tmp_path, textures):
    src, dst = str(textures / "t00.png"), str(tmp_path / "o.png")
    for argv, option in ((["--compression", "11"], "--compression"), (["--blur", "inf"], "--blur"),
                         (["--blur", "nan"], "--blur"), (["--strength", "nan"], "--strength"),
                         (["--min-z", "1"], "--min-z"), (["--scales", ",".join(["1"] * 40)], "--scales"),
                         (["--blur", "1e6"], "--blur")):
        code, _, err = run("generate", src, "-o", dst, *argv)
        assert code == 2 and option in err and len(err.strip().splitlines()) == 1, (argv, err)
    for argv, option in ((["--fov", "0"], "--fov"), (["--fov", "180"], "--fov"), (["--fov", "nan"], "--fov"),
                         (["--ortho", "0"], "--ortho"), (["--camera", "nan,0,0:0,0,0"], "--camera"),
                         (["--light", "dir:0,0,0"], "--light"), (["--light", "dir:nan,1,1"], "--light"),
                         (["--uv-scale", "nan"], "--uv-scale"), (["--size", "0x10"], "--size")):
        code, _, err = run("render", "cube", "-o", str(tmp_path / "r.png"), *argv)
        assert code == 2 and option in err and len(err.strip().splitlines()) == 1, (argv, err)
    assert not (tmp_path / "o.png").exists() and not (tmp_path / "r.png").exists()


def test_alpha_source_on_an_image_without_alpha_is_refused(tmp_path, textures):
    code, _, err = run("generate", str(textures / "t00.png"), "-o", str(tmp_path / "o.png"), "--source", "alpha")
    assert code == 2 and "alpha" in err and "t00.png" in err


def test_outputs_are_checked_before_the_work(tmp_path):
    for argv in (["render", "rocks-sphere", "-o", str(tmp_path / "x.jpg")],
                 ["bake", "--high", "missing.glb", "--low", "missing.glb", "-o", str(tmp_path / "x.jpg")],
                 ["bake", "--high", "a.glb", "--low", "b.glb", "-o", str(tmp_path / "x.png"), "--verify-points", "0"],
                 ["tangents", "missing.glb", "-o", str(tmp_path / "x.obj")]):
        t = time.perf_counter()
        code, _, err = run(*argv)
        assert code == 2 and time.perf_counter() - t < 2 and ("x.jpg" in err or "x.obj" in err or "verify" in err)
    assert list(tmp_path.iterdir()) == []


def test_a_mistyped_builtin_scene_lists_the_names(tmp_path):
    code, _, err = run("render", "rock-sphere", "-o", str(tmp_path / "x.png"))
    assert code == 2 and "rocks-sphere" in err and "did you mean" in err


def test_mips_writes_all_levels_or_none(tmp_path):
    n = tmp_path / "n.png"
    write_normal_map(n, np.dstack([np.zeros((16, 16, 2)), np.ones((16, 16))]).astype(np.float32))
    out = tmp_path / "mips"
    out.mkdir()
    (out / "mip02_4x4.png").write_bytes(b"keep")
    code, _, err = run("mips", str(n), "-o", str(out))
    assert code == 2 and "mip02_4x4.png" in err
    assert names(out) == ["mip02_4x4.png"]


def test_demo_does_not_replace_a_folder_without_force(tmp_path):
    (tmp_path / "mine.txt").write_text("mine")
    code, _, err = run("demo", "-o", str(tmp_path))
    assert code == 2 and "--force" in err and sorted(os.listdir(tmp_path)) == ["mine.txt"]


def test_json_stays_json_for_degenerate_maps(tmp_path):
    one = tmp_path / "one.npy"
    np.save(one, np.float32([[[0, 0, 1]]]))
    code, text, _ = run("check", str(one), "--json")
    assert code == 0 and strict_json(text)["file"] == str(one)
    big = tmp_path / "big.npy"
    np.save(big, np.full((8, 8, 3), 1e38, np.float32))
    code, text, _ = run("check", str(big), "--json")
    assert code == 0 and strict_json(text)["valid"] is False


def test_messages_use_option_names(tmp_path, textures):
    out = tmp_path / "o.png"
    run("generate", str(textures / "t00.png"), "-o", str(out))
    code, _, err = run("generate", str(textures / "t00.png"), "-o", str(out))
    assert code == 2 and err.count("--force") == 1 and "overwrite=True" not in err
    code, _, err = run("generate", str(textures / "t00.png"), "-o", str(tmp_path / "p.png"), "--scales", "1,-1")
    assert code == 2 and err.split("error: ")[1].startswith("argument --scales: ")  # refused where parsed
    code, _, err = run("generate", str(textures / "t00.png"), "-o", str(tmp_path / "p.png"), "--blur", "1e6")
    assert code == 2 and err.split("error: ")[1].startswith(f"{textures / 't00.png'}: --blur")  # by the image


def test_unknown_convention_tag_is_refused_cleanly_or_overridden(tmp_path):
    for value in ("sideways", "\u00e9t\u00e9"):
        p = tmp_path / "tagged.png"
        p.write_bytes(encode_png(np.full((4, 4, 3), 128, np.uint8), text={"normalkit:convention": value}))
        code, _, err = run("check", str(p))  # check reads as stored: the tag does not matter
        assert code == 0
        code, _, err = run("convert", str(p), "-o", str(tmp_path / "c.png"), "--force")
        assert code == 2 and "convention" in err and "--from" in err
        assert run("convert", str(p), "-o", str(tmp_path / "c.png"), "--from", "opengl", "--force")[0] == 0


def test_convert_warns_when_an_untagged_map_looks_directx(tmp_path):
    from normalkit.generate import normals_from_height

    n = normals_from_height(periodic_height(96, seed=5), strength=30, y="directx", bits=8)
    untagged = tmp_path / "dx.png"
    untagged.write_bytes(encode_png(n))
    code, _, err = run("convert", str(untagged), "-o", str(tmp_path / "gl.png"))
    assert code == 0 and "look DirectX" in err and "--from directx" in err


def test_rnm_blend_that_points_into_the_surface_says_so(tmp_path):
    tilt = np.float32([0.9, 0, np.sqrt(1 - 0.81)])
    base = tmp_path / "b.npy"
    np.save(base, np.broadcast_to(tilt, (8, 8, 3)).copy())
    code, _, err = run("blend", str(base), str(base), "-o", str(tmp_path / "o.png"), "--method", "rnm")
    assert code == 0 and "z <= 0" in err


def test_file_system_faults_are_one_line_and_leave_nothing(tmp_path, textures, monkeypatch):
    src = str(textures / "t00.png")
    (tmp_path / "file").write_text("x")
    code, _, err = run("generate", src, "-o", str(tmp_path / "file" / "o.png"))
    assert code == 2 and len(err.strip().splitlines()) == 1

    import errno

    import normalkit.io.images as images

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(images, "encode_png", full)
    out = tmp_path / "out"
    out.mkdir()
    code, _, err = run("generate", src, "-o", str(out / "o.png"))
    assert code == 2 and "No space left" in err and "Traceback" not in err
    assert list(out.iterdir()) == []


def test_internal_errors_exit_70_with_the_traceback_only_under_debug(tmp_path, textures, monkeypatch):
    import normalkit.maps

    def boom(*a, **k):
        raise RuntimeError("boom")

    n = tmp_path / "n.png"
    write_normal_map(n, np.dstack([np.zeros((8, 8, 2)), np.ones((8, 8))]).astype(np.float32))
    monkeypatch.setattr(normalkit.maps, "check_map", boom)
    code, _, err = run("check", str(n))
    assert code == 70 and "internal error" in err and "Traceback" not in err
    code, _, err = run("--debug", "check", str(n))
    assert code == 70 and "Traceback" in err


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_during_the_write_leaves_nothing_behind(tmp_path, sig, status):
    big = tmp_path / "big.png"
    rng = np.random.default_rng(0)
    write_image(big, rng.integers(0, 256, (3072, 3072), dtype=np.uint8))
    out = tmp_path / "out"
    out.mkdir()
    cmd = [sys.executable, "-m", "normalkit", "generate", str(big), "-o", str(out / "n.png"), "--compression", "9",
           "--bits", "16"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(out.iterdir()):  # the temporary file exists
        time.sleep(0.01)
    assert any(out.iterdir()), "no temporary output appeared"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status and "Traceback" not in err and "interrupted" in err
    assert list(out.iterdir()) == []


def test_studio_on_a_port_in_use_is_one_line(tmp_path):
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    try:
        code, _, err = run("studio", "--port", str(s.getsockname()[1]))
    finally:
        s.close()
    assert code == 2 and "--port" in err and len(err.strip().splitlines()) == 1


def test_glb_embedded_image_obeys_the_pixel_limit(tmp_path, monkeypatch, asset):
    from normalkit.errors import NormalkitError
    from normalkit.io import load_scene

    monkeypatch.setenv("NORMALKIT_MAX_PIXELS", str(1000))
    with pytest.raises(NormalkitError, match="over the limit"):
        load_scene(asset("NormalTangentTest.glb"))


def test_header_only_bombs_are_refused_before_decoding(tmp_path):
    import struct
    import zlib

    from normalkit.errors import NormalkitError

    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))

    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(b"\0" * 1000)) + chunk(b"IEND", b""))
    with pytest.raises(NormalkitError, match="over the limit"):
        read_image(bomb)
    trunc = tmp_path / "trunc.png"
    trunc.write_bytes(bomb.read_bytes()[:20])
    with pytest.raises(NormalkitError, match="IHDR"):
        read_image(trunc)
    fifo = tmp_path / "fifo.png"
    os.mkfifo(fifo)
    with pytest.raises(NormalkitError, match="not a regular file"):
        read_image(fifo)


def test_render_says_what_it_drew(tmp_path):
    pytest.importorskip("moderngl")
    from normalkit.io import write_gltf
    from normalkit.mesh import uv_sphere
    from normalkit.scene import Instance, Scene

    m = uv_sphere(6, 8)
    nouv = m.with_(uvs=[])
    glb = tmp_path / "three.glb"
    write_gltf(glb, Scene(instances=[Instance(m.with_(name=f"m{i}"), np.eye(4)) for i in range(3)]))
    code, text, err = run("render", str(glb), "-o", str(tmp_path / "a.png"), "--size", "32x32")
    assert code == 0 and "tangents" not in err and "no mesh has a normal map" in text  # no map: no tangents
    bare = tmp_path / "bare.glb"
    write_gltf(bare, Scene(instances=[Instance(nouv, np.eye(4))]))
    nmap = tmp_path / "n.png"
    write_normal_map(nmap, np.dstack([np.zeros((8, 8, 2)), np.ones((8, 8))]).astype(np.float32))
    code, _, err = run("render", str(bare), "-o", str(tmp_path / "b.png"), "--normal-map", str(nmap))
    assert code == 2 and "--normal-map" in err and "UVs" in err and not (tmp_path / "b.png").exists()


def test_a_longer_wall_is_framed_whole(tmp_path):
    pytest.importorskip("moderngl")
    out = tmp_path / "wall.npy"
    code, _, err = run("render", "brick-wall", "-o", str(out), "--uv-scale", "3", "--size", "160x90", "--aov", "normal")
    assert code == 0, err
    drawn = ~np.isnan(np.load(out)[..., 0])
    cols = np.flatnonzero(drawn.any(axis=0))
    assert cols[0] > 0 and cols[-1] < 159 and cols[-1] - cols[0] > 0.8 * 160  # whole, and not tiny


def test_no_command_compiles_or_loads_numba(tmp_path, textures):
    """The kernels are compiled when the package is built: a fresh process runs generate, convert, encode,
    tangents and bake without importing numba or writing a JIT cache, and says nothing about compiling."""
    from normalkit.io import write_gltf
    from normalkit.mesh import uv_sphere
    from normalkit.scene import Instance, Scene

    n = tmp_path / "n.png"
    write_normal_map(n, np.dstack([np.zeros((8, 8, 2)), np.ones((8, 8))]).astype(np.float32))
    mesh = write_gltf(tmp_path / "s.glb", Scene(instances=[Instance(uv_sphere(6, 8), np.eye(4))]))
    probe = ("import sys, runpy; sys.argv = ['normalkit'] + sys.argv[1:]\n"
             "from normalkit.cli import main\ncode = main()\nprint('NUMBA' if 'numba' in sys.modules else 'none')\n"
             "sys.exit(code)")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    for words in (["generate", str(textures / "t00.png"), "-o", str(tmp_path / "g.png")],
                  ["convert", str(n), "-o", str(tmp_path / "c.png")], ["encode", str(n), "-o", str(tmp_path / "e.dds")],
                  ["tangents", str(mesh), "-o", str(tmp_path / "t.glb")],
                  ["bake", "--high", str(mesh), "--low", str(mesh), "-o", str(tmp_path / "b.png"), "--size", "16"]):
        p = subprocess.run([sys.executable, "-c", probe, *words], capture_output=True, text=True, env=env, timeout=300)
        assert p.returncode == 0, p.stderr
        assert p.stdout.strip().splitlines()[-1] == "none" and "compil" not in p.stderr, (words, p.stderr)
    assert not (tmp_path / "cache").exists()


@pytest.mark.parametrize("closed", [1, 2])
def test_a_closed_standard_stream_keeps_the_exit_status(tmp_path, closed):
    """`normalkit ... 2>&-` (or >&-): Python starts with that stream as None; the status stays 2 for bad input."""
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nxx")
    p = subprocess.run([sys.executable, "-m", "normalkit", "check", str(bad)], capture_output=True, text=True,
                       preexec_fn=lambda: os.close(closed), timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stdout + p.stderr
