"""The renderer's draw calls as data (render/draw.py), without a GL context: which shader variant, which
textures on which units, which uniform values, for materials and settings whose answers are known."""

from __future__ import annotations

import numpy as np

from normalkit.mesh import plane
from normalkit.render import Camera, RenderSettings
from normalkit.render.draw import SAMPLERS, draw_order, features, material_of, uniforms, world_determinant
from normalkit.scene import Instance, Material, Scene, TextureRef


def _scene(mat: Material, world=None) -> Scene:
    mesh = plane(1, 1).with_(material=0)
    return Scene(instances=[Instance(mesh, np.eye(4) if world is None else world)], materials=[mat])


def test_features_follow_the_material_and_the_settings():
    mat = Material(normal_texture=TextureRef(0, texcoord=1), occlusion_texture=TextureRef(1, scale=0.25),
                   metallic_roughness_texture=TextureRef(2), double_sided=True, alpha_mode="MASK")
    mesh = _scene(mat).instances[0].mesh
    f = features(mat, mesh, RenderSettings(shading="pbr"), environment=True, blend=False)
    assert {"HAS_NORMAL_MAP", "HAS_OCCLUSION_MAP", "HAS_METALLIC_ROUGHNESS_MAP", "DOUBLE_SIDED", "ALPHA_MASK",
            "LIGHTING_PBR", "HAS_ENVIRONMENT", "TONEMAP_NEUTRAL"} <= set(f.defines)
    assert {b.prefix: b.unit for b in f.bindings} == {"u_normal": SAMPLERS["u_normal_map"],
                                                       "u_metallic_roughness": 2, "u_occlusion": 3}
    phong = features(mat, mesh, RenderSettings(shading="phong"), environment=True, blend=False)
    assert "HAS_METALLIC_ROUGHNESS_MAP" not in phong.defines and not phong.environment  # phong reads neither
    flat = features(mat, mesh, RenderSettings(normals="flat"), environment=False, blend=False)
    assert "HAS_NORMAL_MAP" not in flat.defines and "NORMALS_FLAT" in flat.defines
    aov = features(mat, mesh, RenderSettings(aov="tangent"), environment=True, blend=False)
    assert "AOV_TANGENT" in aov.defines and not any(d.startswith("TONEMAP") for d in aov.defines)


def test_uniforms_of_a_mirrored_node_and_the_slots_factors():
    mat = Material(normal_texture=TextureRef(0, scale=0.5), occlusion_texture=TextureRef(1, scale=0.25))
    world = np.diag([-2.0, 1.0, 1.0, 1.0])  # mirrored and stretched along x
    scene = _scene(mat, world)
    inst = scene.instances[0]
    s = RenderSettings()
    f = features(mat, inst.mesh, s, environment=False, blend=False)
    u = uniforms(inst, mat, f, s, np.eye(4), np.eye(4), Camera(eye=(0, 0, 3)), [])
    assert u["u_det_sign"] == -1.0 and world_determinant(world) == -2.0
    np.testing.assert_allclose(u["u_world_inverse_transpose"], np.diag([-0.5, 1.0, 1.0]))  # normals by the
    assert (u["u_normal_scale"], u["u_occlusion_strength"]) == (0.5, 0.25)  # inverse transpose
    assert u["u_normal_set"] == 0 and u["u_normal_map"] == SAMPLERS["u_normal_map"]


def test_blended_surfaces_draw_last_far_to_near():
    near, far = Material(alpha_mode="BLEND"), Material(alpha_mode="BLEND")
    m = plane(1, 1)
    scene = Scene(instances=[Instance(m.with_(material=0), np.eye(4)), Instance(m.with_(material=2), np.eye(4)),
                             Instance(m.with_(material=1), np.diag([1.0, 1, 1, 1]) @ _at(-5))],
                  materials=[near, far, Material()])
    order = draw_order(scene, np.eye(4), RenderSettings())
    assert [material_of(scene, i.mesh).alpha_mode for i, _ in order] == ["OPAQUE", "BLEND", "BLEND"]
    assert [blend for _, blend in order] == [False, True, True]
    assert order[1][0].world[2, 3] == -5  # the far one first


def _at(z: float) -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = z
    return t
