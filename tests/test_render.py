import threading

import numpy as np
import pytest

from normalkit import scenes
from normalkit.frame import perturb_normal
from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef
from normalkit.tangents import compute_tangents

from .conftest import angle_deg
from .render_helpers import cell_pairs, pair_angles, settings

render = pytest.importorskip("normalkit.render")


def asset_scene(asset, name):
    from normalkit.io import load_scene

    sc = load_scene(asset(f"{name}.glb"))
    for inst in sc.instances:
        if inst.mesh.tangents is None:
            inst.mesh, _ = compute_tangents(inst.mesh)
    return sc


@pytest.mark.parametrize("name, cells", [("NormalTangentTest", 15), ("NormalTangentMirrorTest", 20)])
def test_mapped_cells_match_the_real_geometry_beside_them(renderer, asset, name, cells):
    """Each normal-mapped quad must reproduce the world normals of the geometry next to it: every cell's
    mean angle below 2 degrees (we reach 1.5 or better), at 1024x1024."""
    sc = asset_scene(asset, name)
    res = renderer.render(sc, settings(sc))
    pairs = cell_pairs(res.mask)
    assert len(pairs) == cells
    means = [a.mean() for a in pair_angles(res.pixels, res.mask, pairs)]
    assert max(means) < 2.0, np.round(means, 2)


@pytest.mark.parametrize("name, wrong", [("NormalTangentTest", {"normal_map_y": "directx"}),
                                         ("NormalTangentMirrorTest", {"normal_map_y": "directx"}),
                                         ("NormalTangentMirrorTest", {"ignore_handedness": True})])
def test_the_comparison_fails_with_green_flipped_or_w_ignored(renderer, asset, name, wrong):
    sc = asset_scene(asset, name)
    res = renderer.render(sc, settings(sc, **wrong))
    means = [a.mean() for a in pair_angles(res.pixels, res.mask, cell_pairs(res.mask))]
    assert max(means) > 20.0  # far outside the 2-degree threshold


@pytest.mark.parametrize("frame", ["mikktspace", "orthonormal"])
def test_gpu_normal_equals_numpy_frame_rule(renderer, frame):
    sc = scenes.rocks_sphere(size=128)
    m = sc.instances[0].mesh
    rng = np.random.default_rng(0)
    t = m.tangents.copy()  # skew the tangents so the interpolated frames are far from orthonormal
    t[:, :3] += rng.normal(scale=0.3, size=(len(t), 3))
    t[:, 3] = np.where(rng.random(len(t)) < 0.3, -1.0, 1.0)
    sc.instances[0].mesh = m.with_(tangents=t)
    base = render.RenderSettings(size=(160, 160), camera=render.Camera(eye=(0, 0.5, 3.2)), frame=frame)

    def aov(name):
        base.aov = name
        return renderer.render(sc, base)

    n, vn, vt, mm = aov("normal"), aov("interp-normal"), aov("interp-tangent"), aov("normal-map")
    inside = n.mask & vn.mask & vt.mask
    want = perturb_normal(vn.pixels[inside, :3], vt.pixels[inside, :3], vt.pixels[inside, 3], mm.pixels[inside, :3],
                          frame=frame)
    err = angle_deg(n.pixels[inside, :3], want)
    assert inside.sum() > 5000 and err.max() < 0.05


def _flat_map_scene(mesh, *, double_sided=False):
    flat = np.full((8, 8, 3), 0.5, np.float32)
    flat[..., 2] = 1.0  # exactly (0, 0, 1) after unpacking
    mat = Material(normal_texture=TextureRef(0), base_color=(0.8, 0.7, 0.6, 1.0), double_sided=double_sided)
    mesh, _ = compute_tangents(mesh)
    return Scene(instances=[Instance(mesh.with_(material=0), np.eye(4))], materials=[mat],
                 images=[ImageData(b"", "", "flat", flat)])


def test_flat_map_reproduces_vertex_shading_exactly(renderer):
    from normalkit.mesh import uv_sphere

    sc = _flat_map_scene(uv_sphere(24, 48))
    lights = [render.Light(vector=(-0.5, 0.6, 0.8)), render.Light("point", (2, 1, 2), intensity=3)]
    s = render.RenderSettings(size=(128, 128), camera=render.Camera(eye=(0, 0, 3.5)), lights=lights)
    mapped = renderer.render(sc, s).pixels
    s.normals = "vertex"
    vertex = renderer.render(sc, s).pixels
    assert np.array_equal(mapped, vertex)


def _face_brightness(renderer, sc, light, shading):
    cam = render.Camera(eye=(3.0, 2.4, 3.6))
    s = render.RenderSettings(size=(128, 128), camera=cam, lights=[render.Light(vector=light)], ambient=0.0,
                              specular=0.0, normals="vertex", aov="normal")
    geo = renderer.render(sc, s)
    s.aov, s.normals = None, shading
    img = renderer.render(sc, s).pixels[..., :3].astype(float).mean(-1)
    out = {}
    for axis, name in ((0, "+X"), (1, "+Y"), (2, "+Z")):
        sel = geo.mask & (geo.pixels[..., axis] > 0.9)
        out[name] = img[sel].mean()
    return out


def test_cube_faces_light_up_as_the_lecture_shows(renderer):
    sc = scenes.cube_scene(size=128)
    for light, face in (((1, 0, 0), "+X"), ((0, 1, 0), "+Y"), ((0, 0, 1), "+Z")):
        right = _face_brightness(renderer, sc, light, "normal-mapped")
        assert max(right, key=right.get) == face  # tangent space: the face toward the light is lit
        assert right[face] > 3 * max(v for k, v in right.items() if k != face)
    # the wrong way: the map's +Z taken as world +Z for every face, so a light along +Z lights all faces
    # alike and a light along +X lights none of them
    wrong_z = _face_brightness(renderer, sc, (0, 0, 1), "world-space")
    assert min(wrong_z.values()) > 0.8 * max(wrong_z.values())
    wrong_x = _face_brightness(renderer, sc, (1, 0, 0), "world-space")
    right_x = _face_brightness(renderer, sc, (1, 0, 0), "normal-mapped")
    assert wrong_x["+X"] < 0.5 * right_x["+X"]


def test_double_sided_back_faces_flip_the_frame(renderer):
    from normalkit.mesh import plane

    sc = _flat_map_scene(plane(2, 2), double_sided=True)
    s = render.RenderSettings(size=(64, 64), camera=render.Camera(eye=(0, 0, -3)), aov="normal")
    back = renderer.render(sc, s)
    assert back.mask.sum() > 1000 and np.allclose(back.pixels[back.mask, :3], [0, 0, -1], atol=1e-5)
    sc.materials[0].double_sided = False
    assert renderer.render(sc, s).mask.sum() == 0  # single-sided back faces are culled


def test_mirroring_world_matrix_flips_handedness(renderer):
    """A node scaled by -1 in x shows the mirror image of the unmirrored mapped normals."""
    sc = scenes.brick_wall(size=128)
    s = render.RenderSettings(size=(96, 96), camera=render.Camera(eye=(0, 0, 3), ortho=1.0), aov="normal")
    a = renderer.render(sc, s)
    sc.instances[0].world = np.diag([-1.0, 1.0, 1.0, 1.0])
    b = renderer.render(sc, s)
    mirrored = b.pixels[:, ::-1, :3] * np.array([-1, 1, 1])
    both = a.mask & b.mask[:, ::-1]
    assert both.sum() > 5000
    assert np.median(angle_deg(a.pixels[both, :3], mirrored[both])) < 1.0


def test_renders_are_deterministic(renderer):
    sc = scenes.rocks_sphere(size=128)
    s = render.RenderSettings(size=(96, 96))
    assert np.array_equal(renderer.render(sc, s).pixels, renderer.render(sc, s).pixels)


@pytest.mark.parametrize("name", ["rocks-sphere", "brick-wall", "cube"])
def test_golden_images(renderer, name):
    from normalkit.io import read_image

    from .golden.make_golden import HERE, golden_settings

    want = read_image(HERE / f"{name}.png").pixels.astype(int)
    got = renderer.render(scenes.builtin(name, size=256), golden_settings(name)).pixels[..., :3].astype(int)
    diff = np.abs(got - want)
    assert diff.mean() < 1.0 and np.percentile(diff, 99.5) < 24


def test_render_worker_owns_the_context_on_its_thread():
    sc = scenes.brick_wall(size=64)
    with render.RenderWorker() as worker:
        results = []
        threads = [threading.Thread(target=lambda: results.append(worker.render(
            sc, render.RenderSettings(size=(32, 32))).result(timeout=60))) for _ in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert len(results) == 3 and all(np.array_equal(r.pixels, results[0].pixels) for r in results)


def test_bad_settings_are_named(renderer):
    from normalkit.errors import NormalkitError

    sc = scenes.brick_wall(size=64)
    for kw, word in (({"shading": "toon"}, "shading"), ({"aov": "depth"}, "aov"), ({"size": (0, 10)}, "size"),
                     ({"frame": "tbn"}, "frame")):
        with pytest.raises(NormalkitError, match=word):
            renderer.render(sc, render.RenderSettings(**kw))



def test_glsl_lighting_equals_its_numpy_twin(renderer):
    """shaders/lighting.glsl and normalkit.shading.blinn_phong are the same equations: a plane facing a
    far orthographic camera (view along +Z), lit by one directional light, one colour everywhere."""
    from normalkit.mesh import plane
    from normalkit.shading import blinn_phong, linear_to_srgb

    base = (0.6, 0.45, 0.3, 1.0)
    sc = Scene(instances=[Instance(plane(2, 2).with_(material=0), np.eye(4))],
               materials=[Material(base_color=base)])
    light = (-0.3, 0.5, 0.8)
    s = render.RenderSettings(size=(32, 32), camera=render.Camera(eye=(0, 0, 1e4), ortho=0.5, near=1.0, far=2e4),
                              lights=[render.Light(vector=light)], ambient=0.07, specular=0.4, shininess=20.0,
                              samples=1)
    got = renderer.render(sc, s).pixels[16, 16, :3].astype(float)
    lin = blinn_phong(np.float32([[0, 0, 1]]), np.float32([base[:3]]), np.array(light), np.array([0, 0, 1.0]),
                      ambient=0.07, specular=0.4, shininess=20.0)
    want = np.round(linear_to_srgb(lin)[0] * 255)
    assert np.abs(got - want).max() <= 1


def test_replacing_an_image_or_mesh_of_a_scene_is_seen(renderer):
    """The renderer caches GPU resources per object: a scene whose image or mesh is replaced by another
    object must render with the new one (not with what an old index or a reused id pointed to)."""
    sc = scenes.brick_wall(size=64)
    s = render.RenderSettings(size=(48, 48), camera=render.Camera(eye=(0, 0, 3), ortho=1.2), aov="normal-map")
    before = renderer.render(sc, s).pixels
    flat = np.zeros((4, 4, 3), np.uint8)
    flat[...] = (128, 128, 255)
    sc.images[1] = ImageData(b"", "", "flat", flat)  # same index, a new image
    after = renderer.render(sc, s).pixels
    assert not np.array_equal(before, after) and np.allclose(after[after[..., 3] > 0, 2], 1.0, atol=1e-5)
    sc.instances[0].mesh = sc.instances[0].mesh.with_(uvs=[sc.instances[0].mesh.uvs[0] * 0.0 + 0.25])
    s.aov = "uv"
    uv = renderer.render(sc, s)
    assert np.allclose(uv.pixels[uv.mask, :2], 0.25)


def test_a_new_scene_never_reuses_the_previous_scenes_buffers(renderer):
    """Scenes made and dropped one after another (their ids may be reused) each render as themselves."""
    import gc

    s = render.RenderSettings(size=(48, 48), camera=render.Camera(eye=(0, 0, 3), ortho=1.2), aov="uv")
    want = {}
    for name in ("brick-wall", "cube"):
        want[name] = renderer.render(scenes.builtin(name, size=64), s).pixels
        renderer._forget(None)
    for _ in range(6):
        for name in ("brick-wall", "cube"):
            sc = scenes.builtin(name, size=64)
            assert np.array_equal(renderer.render(sc, s).pixels, want[name])
            del sc
            gc.collect()


def test_a_mesh_is_uploaded_once_for_all_its_passes(renderer):
    sc = scenes.brick_wall(size=64)
    s = render.RenderSettings(size=(32, 32))
    renderer.render(sc, s)
    for aov in ("normal", "uv", "tangent"):
        renderer.render(sc, render.RenderSettings(size=(32, 32), aov=aov))
    assert len(renderer._buffers) == 1 and len(renderer._vaos) == 4  # one upload, a vertex array per program



def test_two_renderers_in_one_thread_draw_the_same_picture(renderer):
    """A second Renderer makes its own context current; drawing with the first afterwards must still work."""
    sc = scenes.builtin("rocks-sphere")
    s = render.RenderSettings(size=(96, 96))
    first = renderer.render(sc, s).pixels
    other = render.Renderer()
    try:
        assert np.array_equal(other.render(sc, s).pixels, first)
        assert np.array_equal(renderer.render(sc, s).pixels, first)
    finally:
        other.release()
    assert np.array_equal(renderer.render(sc, s).pixels, first)
