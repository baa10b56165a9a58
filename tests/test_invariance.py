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
