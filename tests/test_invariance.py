"""The same surface, placed two ways, renders the same: by a node's scale (uniform, tiny, non-uniform, mirroring)
or with that transform built into its vertices. three.js and the Khronos renderer show no difference; neither may
normalkit (the world normal and tangent are normalised after the model matrix, as the NumPy twin
``Mesh.transformed`` and the baker do)."""

from __future__ import annotations

import numpy as np
import pytest

from normalkit.codec import encode
from normalkit.generate import normals_from_height
from normalkit.mesh import plane
from normalkit.render import Camera, Light, RenderSettings
from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef
from normalkit.tangents import compute_tangents

from .conftest import periodic_height


def _scene(world: np.ndarray, *, baked: bool) -> Scene:
    mesh, _ = compute_tangents(plane(2.0, 2.0).with_(material=0))
    n = encode(normals_from_height(periodic_height(128, seed=3), strength=16.0), bits=8)
    mat = Material(normal_texture=TextureRef(0), base_color=(0.8, 0.8, 0.8, 1.0), double_sided=True)
    inst = Instance(mesh.transformed(world), np.eye(4)) if baked else Instance(mesh, world)
    return Scene(instances=[inst], materials=[mat], images=[ImageData(b"", "image/png", "n", n)])


def _settings(world: np.ndarray) -> RenderSettings:
    centre = world[:3, 3]
    lo = np.abs(world[:3, :3]).sum(axis=1)  # the plane's half-extent along each axis (plane is 2x2 in x, y)
    span = float(max(lo[0], lo[1]))
    return RenderSettings(size=(160, 160), shading="phong", samples=1,
                          camera=Camera(eye=tuple(centre + (0.0, 0.0, 3.0 * span)), target=tuple(centre)),
                          lights=[Light("directional", (-0.5, 0.6, 0.62), intensity=1.0)])


@pytest.mark.parametrize("diag", [(2, 2, 2), (0.5, 0.5, 0.5), (0.01, 0.01, 0.01), (2, 1, 0.5), (-1, 1, 1),
                                  (1, -2, 1)], ids=["x2", "x0.5", "x0.01", "non-uniform", "mirror-x", "mirror-y2"])
def test_a_node_scale_renders_as_the_same_scale_in_the_vertices(renderer, diag):
    world = np.diag([*map(float, diag), 1.0])
    world[:3, 3] = (0.3, -0.2, 0.1)
    s = _settings(world)
    by_node = renderer.render(_scene(world, baked=False), s).pixels[..., :3].astype(int)
    by_vertices = renderer.render(_scene(world, baked=True), s).pixels[..., :3].astype(int)
    covered = (by_node.sum(axis=2) > 0) | (by_vertices.sum(axis=2) > 0)
    assert covered.mean() > 0.2
    diff = np.abs(by_node - by_vertices)[covered]
    assert diff.mean() <= 1.0, (diag, diff.mean())
    # and the map shows: without it the picture differs a lot
    import dataclasses

    flat = renderer.render(_scene(world, baked=False), dataclasses.replace(s, normals="vertex")).pixels[..., :3]
    assert np.abs(by_node - flat.astype(int))[covered].mean() > 5


def _quad(tangents: np.ndarray | None = None):
    from normalkit.mesh import Mesh

    n = 16  # a 16x16-cell grid over [0, 1]², normal +Z
    g = np.linspace(0.0, 1.0, n + 1, dtype=np.float32)
    x, y = np.meshgrid(g, g)
    pos = np.stack([x.ravel(), y.ravel(), np.zeros(x.size, np.float32)], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    uv0 = np.stack([x.ravel(), y.ravel()], axis=1).astype(np.float32)
    uv1 = np.stack([1.0 - uv0[:, 1], uv0[:, 0]], axis=1).astype(np.float32)  # a quarter turn of set 0
    normals = np.tile(np.array([0, 0, 1], np.float32), (len(pos), 1))
    return Mesh(positions=pos, faces=faces, normals=normals, uvs=[uv0, uv1], tangents=tangents, material=0)


def test_tangents_come_from_the_uv_set_the_normal_texture_reads(tmp_path):
    """A TEXCOORD_1 normal map on a file without TANGENT renders as the same file with the analytic tangent of
    set 1: u1 grows along -y, so T = (0, -1, 0), and a rotation of the UVs keeps the handedness of set 0."""
    pytest.importorskip("moderngl")
    import json

    from normalkit.io import write_gltf
    from normalkit.ops import RenderOptions, render

    from .test_cli import run

    w0 = float(compute_tangents(_quad())[0].tangents[0, 3])
    np.testing.assert_allclose(compute_tangents(_quad())[0].tangents[:, :3], [[1, 0, 0]] * 289, atol=1e-6)
    analytic = np.tile(np.array([0.0, -1.0, 0.0, w0], np.float32), (289, 1))
    n = encode(normals_from_height(periodic_height(64, seed=8), strength=10.0), bits=8)
    mat = Material(normal_texture=TextureRef(0, texcoord=1))
    for name, mesh in (("bare", _quad()), ("analytic", _quad(analytic))):
        write_gltf(tmp_path / f"{name}.glb", Scene(instances=[Instance(mesh, np.eye(4))], materials=[mat],
                                                  images=[ImageData(b"", "image/png", "n", n)]))
    aov = {}
    for name in ("bare", "analytic"):
        for what in ("tangent", "normal"):
            out = tmp_path / f"{name}_{what}.npy"
            render(str(tmp_path / f"{name}.glb"), out, RenderOptions(aov=what, size="96x96", ortho=0.6,
                                                                     camera="0.5,0.5,2:0.5,0.5,0"))
            aov[name, what] = np.load(out)
    mask = ~np.isnan(aov["bare", "normal"][..., 0])
    assert mask.mean() > 0.5
    np.testing.assert_allclose(aov["bare", "tangent"][mask], [[0, -1, 0]] * int(mask.sum()), atol=1e-4)
    cos = np.clip((aov["bare", "normal"][mask] * aov["analytic", "normal"][mask]).sum(axis=1), -1, 1)
    assert np.degrees(np.arccos(cos)).mean() <= 0.5
    code, text, _ = run("tangents", str(tmp_path / "bare.glb"), "-o", str(tmp_path / "t.glb"), "--json")
    assert code == 0 and set(json.loads(text)["uv_sets"].values()) == {1}  # and says which set
    code, text, _ = run("info", str(tmp_path / "bare.glb"), "--json")
    assert json.loads(text)["primitives"][0]["tangent_uv_set"] == 1


def test_edges_are_written_with_straight_alpha(renderer):
    """An antialiased emissive quad: over transparent, an edge texel holds the quad's own colour (PNG's straight
    alpha), and composited over black as PNG says it equals the render over black."""
    mesh = plane(1.2, 1.2).with_(material=0)
    turn = np.eye(4)
    c, s_ = np.cos(0.5), np.sin(0.5)
    turn[:2, :2] = [[c, -s_], [s_, c]]  # edges across the pixel grid
    scene = Scene(instances=[Instance(mesh, turn)],
                  materials=[Material(base_color=(0, 0, 0, 1), emissive=(0.3, 0.5, 0.6), roughness=1.0)])
    kw = dict(size=(96, 96), shading="pbr", lights=[], environment=None, tone_mapping="none", samples=4,
              camera=Camera(eye=(0.0, 0.0, 3.0)))
    clear = renderer.render(scene, RenderSettings(**kw)).pixels.astype(float)
    black = renderer.render(scene, RenderSettings(**kw, background=(0.0, 0.0, 0.0))).pixels.astype(float)
    a = clear[..., 3]
    inside, edge = a == 255, (a >= 64) & (a < 255)
    assert inside.sum() > 1000 and edge.sum() > 50
    colour = clear[inside, :3].mean(axis=0)
    assert np.abs(clear[edge, :3] - colour).max() <= 3  # 8-bit premultiplied texels, divided by alpha
    over_black = clear[..., :3] * a[..., None] / 255
    assert np.abs(over_black - black[..., :3]).max() <= 1.0 and (black[..., 3] == 255).all()
