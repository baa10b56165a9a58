"""The README's examples, as written: every command line of its command table and its Python block run here on
stand-in files with the names the README uses, so that the first thing a user copies does what it says."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest

from .conftest import periodic_height
from .test_cli import run
from .test_fuzz import OBJ

README = Path(__file__).resolve().parents[1] / "README.md"
# Lines not run here, and where they are tested instead.
ELSEWHERE = {
    "studio": "a server that runs until stopped, and --open starts a browser: tests/test_studio.py",
}


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def _command_lines() -> list[list[str]]:
    """The README's first shell block after the set-up one: the command table."""
    block = next(b for b in _blocks("sh") if "normalkit generate" in b)
    return [shlex.split(line, comments=True) for line in block.splitlines() if line.startswith("normalkit ")]


@pytest.fixture
def stand_ins(tmp_path, monkeypatch):
    """The files the README names, made small, in a folder that is the working directory."""
    import cv2

    from normalkit.bake.examples import panel_pair
    from normalkit.codec import encode
    from normalkit.generate import normals_from_height
    from normalkit.io import write_gltf, write_image, write_normal_map
    from normalkit.mesh import uv_sphere
    from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef

    monkeypatch.chdir(tmp_path)
    h = periodic_height(64)
    write_image("rocks_height.png", np.round(h * 255).astype(np.uint8))
    rgb = np.round(np.dstack([h, h * 0.8, h * 0.6]) * 255).astype(np.uint8)
    cv2.imwrite("albedo.jpg", rgb[..., ::-1])
    cv2.imwrite("photo.jpg", rgb[..., ::-1])
    Path("textures").mkdir()
    for i in range(3):
        write_image(f"textures/t{i}.png", np.round(periodic_height(32, seed=i) * 255).astype(np.uint8))
    n = normals_from_height(h, strength=6.0, edges="wrap")
    write_normal_map("n_dx.png", n, y="directx")  # the same Y+ normals, stored with green down
    write_normal_map("base.png", n)
    write_normal_map("unknown.png", n)
    write_image("bricks_albedo.png", rgb)
    write_normal_map("detail.png", normals_from_height(periodic_height(64, seed=9), strength=3.0, edges="wrap"))

    sphere = uv_sphere(24, 48).with_(material=0)
    mat = Material(name="rock", base_color=(0.8, 0.7, 0.6, 1.0), normal_texture=TextureRef(0), metallic=0.3,
                   roughness=0.5)
    scene = Scene(instances=[Instance(sphere, np.eye(4))], materials=[mat],
                  images=[ImageData(b"", "image/png", "n", encode(n))])
    write_gltf("model.glb", scene)
    write_gltf("DamagedHelmet.glb", scene)  # the README's file is the Khronos sample; any glTF does here
    Path("scan.obj").write_bytes(OBJ)
    cv2.imwrite("sky.hdr", np.random.default_rng(2).random((32, 64, 3)).astype(np.float32) * 2)
    high, low = panel_pair(resolution=64)
    write_gltf("sculpt.glb", Scene(instances=[Instance(high, np.eye(4))]))
    write_gltf("game.glb", Scene(instances=[Instance(low, np.eye(4))]))
    Path("jobs.csv").write_text("command,input,output,strength\ngenerate,rocks_height.png,jobs/r_n.png,4\n")
    return tmp_path


def test_every_command_line_in_the_readme_runs(stand_ins):
    from distributed import LocalCluster

    lines = _command_lines()
    assert len(lines) >= 20, "the README's command table was not found"
    ran = set()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        for argv in lines:
            command = argv[1]
            if command in ELSEWHERE:
                continue
            argv = [a.replace("tcp://HOST:8786", cluster.scheduler_address) for a in argv]
            if "-o" in argv and argv[argv.index("-o") + 1].endswith("/"):  # alternatives into one folder:
                shutil.rmtree(argv[argv.index("-o") + 1], ignore_errors=True)  # each as on its own
            code, out, err = run(*argv[1:])
            assert code == 0, (" ".join(argv), err)
            ran.add(command)
    assert Path("out/t0_normal.png").exists() and Path("mips").is_dir() and Path("jobs/r_n.png").exists()
    assert Path("game_n.png").exists() and Path("demo-out/index.html").exists()
    assert np.load("n.npy").shape[-1] == 3
    from normalkit.io import read_normal_map  # convert --to opengl undid the DirectX file's green flip

    converted, original = read_normal_map("n_gl.png")[0], read_normal_map("base.png")[0]
    np.testing.assert_allclose(converted, original, atol=2 / 127)
    commands = {a[1] for a in lines}
    assert ran == commands - set(ELSEWHERE)


def test_the_readme_python_block_runs(stand_ins):
    """The Python block, on the stand-in files it names."""
    code = next(b for b in _blocks("python") if "import normalkit as nk" in b)
    assert "panel_pair()" in code and "size=2048" in code
    code = code.replace("panel_pair()", "panel_pair(resolution=32)").replace("size=2048", "size=64")  # small
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)
    assert namespace["result"].pixels.shape == (540, 960, 4)
    assert namespace["baked"].normals.shape == (64, 64, 3)
    report = namespace["baked"].report  # the values the README gives bake clean: every ray reaches the panel
    assert report.misses == 0 and sum(report.fallbacks.values()) == 0 and report.warnings == [], report.warnings
    assert Path("model_t.glb").exists() and Path("bricks_n.png").exists()
    assert namespace["done"].outputs == [Path("rocks_n.png")] and namespace["done"].summary == "wrote rocks_n.png"
