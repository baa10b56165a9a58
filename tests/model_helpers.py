"""What the mesh-format tests share (tests/test_fbx.py, tests/test_usd.py): a file's one mesh in world space,
angles between unit vectors, and the two checks every format passes against the glTF it came from."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .test_cli import run

ASSETS = Path(__file__).parent / "assets"


def world_mesh(scene):
    assert len(scene.instances) == 1
    inst = scene.instances[0]
    return inst.mesh.transformed(inst.world)


def angles(a, b):
    """Degrees between rows (atan2 of |a x b| and a . b: exact near 0, where arccos is not)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b)))


def assert_renders_as_the_gltf(renderer, path: Path, gltf: Path | None = None, eye=(0.0, 0.2, 3.0),
                               p99: float = 2) -> None:
    """A model in another format renders as its glTF (as `render` loads both: missing tangents computed) within
    1/255 on average; by default NormalTangentMirrorTest."""
    from normalkit.ops.rendering import load_render_scene
    from normalkit.render import Camera, RenderSettings

    gltf = gltf or ASSETS / "gltf" / "NormalTangentMirrorTest.glb"
    settings = RenderSettings(size=(240, 160), camera=Camera(eye=eye), shading="phong", samples=1)
    a = renderer.render(load_render_scene(str(gltf), notes=[])[0], settings).pixels
    scene, _ = load_render_scene(str(path), notes=[])
    b = renderer.render(scene, settings).pixels
    both = (a[..., 3] > 0) & (b[..., 3] > 0)
    diff = np.abs(a[..., :3].astype(int) - b[..., :3].astype(int))[both]
    assert both.mean() > 0.2 and diff.mean() < 1.0 and np.percentile(diff, 99) <= p99, (both.mean(), diff.mean())


def assert_bakes_as_the_gltf_pair(tmp_path: Path, high_file: Path, low_file: Path) -> None:
    """The rock pair in another format bakes the map its glTF pair bakes, within one 8-bit step."""
    from normalkit.bake.examples import bumpy_sphere_pair
    from normalkit.io import read_image, write_gltf
    from normalkit.scene import Instance, Scene
    from normalkit.tangents import compute_tangents

    high, low = bumpy_sphere_pair(subdivisions=4)  # what Blender and three.js read to write the pairs
    low, _ = compute_tangents(low)
    write_gltf(tmp_path / "h.glb", Scene(instances=[Instance(high, np.eye(4))]))
    write_gltf(tmp_path / "l.glb", Scene(instances=[Instance(low, np.eye(4))]))
    common = ["--size", "128", "--extrusion", "0.1", "--max-distance", "0.2"]
    assert run("bake", "--high", str(tmp_path / "h.glb"), "--low", str(tmp_path / "l.glb"), "-o",
               str(tmp_path / "g.png"), *common)[0] == 0
    code, _, err = run("bake", "--high", str(high_file), "--low", str(low_file), "-o", str(tmp_path / "o.png"),
                       *common)
    assert code == 0, err
    g, o = read_image(tmp_path / "g.png").pixels.astype(int), read_image(tmp_path / "o.png").pixels.astype(int)
    assert np.abs(g - o).max() <= 1 and (g != o).mean() < 0.05
