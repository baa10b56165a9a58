"""glTF metallic-roughness shading: analytic truths (GGX normalisation, white furnace, energy bounds), the
GLSL against its NumPy twin, and each material feature changing the image exactly where the material says."""

import numpy as np
import pytest

from normalkit import pbr
from normalkit.environment import prefilter, uniform_environment
from normalkit.mesh import plane, uv_sphere
from normalkit.scene import ImageData, Instance, Light, Material, Scene, TextureRef
from normalkit.shading import linear_to_srgb

render = pytest.importorskip("normalkit.render")


@pytest.fixture(scope="module")
def furnace():
    return prefilter(uniform_environment(1.0), name="furnace")


def _sphere(material: Material, **kw) -> Scene:
    return Scene(instances=[Instance(uv_sphere(48, 96).with_(material=0), np.eye(4))], materials=[material], **kw)


ORTHO = render.Camera(eye=(0.0, 0.0, 4.0), ortho=1.05)
LIGHT_DIR = np.array([-0.5, 0.6, 0.8]) / np.linalg.norm([-0.5, 0.6, 0.8])


def _settings(**kw):
    base = dict(size=(96, 96), camera=ORTHO, shading="pbr", environment=None, output="linear", samples=1,
                lights=[Light(vector=tuple(LIGHT_DIR), intensity=1.0)])
    base.update(kw)
    return render.RenderSettings(**base)


# ------------------------------------------------------------------ analytic
@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.5, 1.0])
def test_ggx_distribution_integrates_to_one_projected(alpha):
    """Integral of D(h) (n.h) over the hemisphere is 1 (the microfacets' projected area is the surface's)."""
    mu = np.linspace(0, 1, 400001)
    integrand = pbr.d_ggx(alpha, mu) * mu * 2 * np.pi
    assert np.trapezoid(integrand, mu) == pytest.approx(1.0, abs=2e-4)


@pytest.mark.parametrize("roughness", [0.3, 0.6, 1.0])
@pytest.mark.parametrize("nv", [0.02, 0.1, 0.5, 1.0])
def test_energy_stays_bounded_at_every_angle(nv, roughness):
    """A white metal reflects at most what arrives, down to grazing views. A white dielectric can exceed 1 at
    grazing angles: Appendix B's fresnel_mix weights a Lambert base by 1 - F(v.h), which is not energy
    conserving (measured maximum 1.33 at n.v = 0.02, roughness 0.3); it stays bounded."""
    metal = pbr.directional_albedo(nv, (1, 1, 1), 1.0, roughness, 400, 400)[0]
    dielectric = pbr.directional_albedo(nv, (1, 1, 1), 0.0, roughness, 400, 400)[0]
    assert 0 < metal <= 1.0 + 1e-3
    assert 0 < dielectric <= 1.35


def test_split_sum_table_matches_quadrature():
    """The importance-sampled table (A, B) against the hemisphere quadrature of the same BRDF: for f0 = 1 the
    specular albedo is A + B, for f0 = 0 it is B."""
    lut = pbr.brdf_lut()
    size = lut.shape[0]
    assert (lut.sum(-1) <= 1.0 + 2e-3).all() and (lut >= 0).all()
    for i, j in ((8, 8), (16, 24), (28, 4), (31, 31)):
        nv, rough = (j + 0.5) / size, (i + 0.5) / size
        if rough < 0.25:
            continue  # quadrature cannot resolve very narrow lobes
        white = pbr.directional_albedo(nv, (1, 1, 1), 1.0, rough, 600, 300)[0]
        assert lut[i, j].sum() == pytest.approx(white, abs=0.01)


# ------------------------------------------------------------------ the GLSL against its twin
@pytest.mark.parametrize("metallic, roughness, base", [(0.0, 0.5, (0.8, 0.4, 0.2)), (1.0, 0.3, (0.9, 0.7, 0.3)),
                                                       (0.5, 0.8, (0.3, 0.6, 0.9)), (0.0, 0.05, (1, 1, 1))])
def test_gl_brdf_equals_the_numpy_twin(renderer, metallic, roughness, base):
    """Appendix B in brdf.glsl = Appendix B in normalkit.pbr, pixel by pixel, for one directional light."""
    sc = _sphere(Material(base_color=(*base, 1.0), metallic=metallic, roughness=roughness))
    n = renderer.render(sc, _settings(aov="normal"))
    lit = renderer.render(sc, _settings())
    sel = n.mask & lit.mask
    normals = n.pixels[sel][:, :3].astype(np.float64)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    v = np.array(ORTHO.eye) - normals  # on the unit sphere the position is the normal
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    diff, spec = pbr.brdf_lobes(normals, v, np.broadcast_to(LIGHT_DIR, normals.shape), base, metallic, roughness)
    want = diff + spec
    got = lit.pixels[sel][:, :3]
    err = np.abs(got - want) / np.maximum(1.0, want)
    assert sel.sum() > 4000
    assert np.percentile(err, 99) < 2e-3 and err.max() < 0.05, (np.percentile(err, 99), err.max())


def test_rough_dielectric_diffuse_is_the_phong_lambert_term(renderer):
    """Metallic 0, roughness 1: the PBR path's diffuse lobe is the Phong path's Lambert term times
    (1 - F(v.h)) / pi, v toward the eye (from the unit sphere's points, which are their normals)."""
    sc = _sphere(Material(base_color=(0.7, 0.5, 0.3, 1.0), metallic=0.0, roughness=1.0))
    p = renderer.render(sc, _settings(aov="diffuse"))
    q = renderer.render(sc, _settings(aov="diffuse", shading="phong", ambient=0.0))
    n = renderer.render(sc, _settings(aov="normal"))
    sel = p.mask & q.mask & n.mask
    v = np.array(ORTHO.eye) - n.pixels[sel][:, :3]
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    h = v + LIGHT_DIR
    vh = (v * h).sum(1) / np.linalg.norm(h, axis=1)
    factor = (1 - (0.04 + 0.96 * (1 - vh) ** 5)) / np.pi
    assert sel.sum() > 4000
    np.testing.assert_allclose(p.pixels[sel][:, :3], q.pixels[sel][:, :3] * factor[:, None], atol=2e-5, rtol=2e-3)


@pytest.mark.parametrize("roughness", [0.05, 0.3, 0.7, 1.0])
@pytest.mark.parametrize("metallic", [0.0, 1.0])
def test_white_furnace(renderer, furnace, metallic, roughness):
    """Base colour 1 in a uniform white environment, no other light: never brighter than the environment;
    a white dielectric gives back all of it, a smooth white metal nearly all (the rest is multiple scattering
    that a single-scattering BRDF loses, more of it the rougher the metal)."""
    sc = _sphere(Material(metallic=metallic, roughness=roughness))
    res = renderer.render(sc, _settings(environment=furnace, lights=[]))
    rgb = res.pixels[res.mask][:, :3]
    assert rgb.max() <= 1.0 + 2e-3
    if metallic == 0.0:
        assert rgb.min() >= 0.995
    elif roughness <= 0.3:
        assert np.median(rgb) >= 0.95
    else:  # single scattering only: a rough metal loses up to 70 % (test_energy_stays_bounded_at_every_angle)
        assert np.median(rgb) >= 0.3


@pytest.mark.parametrize("name, curve", [("neutral", pbr.tonemap_neutral), ("aces", pbr.tonemap_aces)])
def test_tone_mapping_is_the_published_curve(renderer, name, curve):
    """The 8-bit output is sRGB(curve(linear x 2^EV)): Khronos PBR Neutral, and three.js's ACES fit."""
    sc = _sphere(Material(base_color=(1.0, 0.6, 0.3, 1.0), metallic=0.0, roughness=0.4))
    lights = [Light(vector=tuple(LIGHT_DIR), intensity=6.0)]  # bright: most pixels above the knee
    lin = renderer.render(sc, _settings(lights=lights, exposure=0.5))
    srgb = renderer.render(sc, _settings(lights=lights, output="srgb8", tone_mapping=name, exposure=0.5))
    sel = lin.mask & srgb.mask
    want = np.round(linear_to_srgb(curve(lin.pixels[sel][:, :3])) * 255)  # linear output includes the exposure
    assert np.abs(srgb.pixels[sel][:, :3].astype(int) - want).max() <= 1


@pytest.mark.parametrize("metallic", [0.0, 1.0])
def test_default_light_does_not_clip_white(renderer, metallic):
    """A white untextured mesh under the PBR path's default light, environment and tone mapping: no pixel at
    250 or more (the Phong path's white clips on about a fifth of its pixels)."""
    sc = _sphere(Material(metallic=metallic, roughness=1.0 if metallic else 0.5))
    res = renderer.render(sc, render.RenderSettings(size=(160, 160), shading="pbr"))
    rgb = res.pixels[res.mask][:, :3]
    assert rgb.max() < 250 and rgb.mean() > 90
    phong = renderer.render(sc, render.RenderSettings(size=(160, 160), shading="phong"))
    assert (phong.pixels[phong.mask][:, :3].max(1) >= 250).mean() > 0.1  # the check can fail: Phong's white clips


# ------------------------------------------------------------------ material features, where the material says
def _halves(left, right, size: int = 64) -> np.ndarray:
    img = np.empty((size, size, len(left)), np.uint8)
    img[:, : size // 2] = left
    img[:, size // 2:] = right
    return img


def _quad_scene(material: Material, images, *, z: float = 0.0, uv1=None) -> Scene:
    q = plane(1.4, 1.4)  # wider than the view: every pixel covered
    if uv1 is not None:
        q = q.with_(uvs=[q.uvs[0], uv1(q.uvs[0])])
    world = np.eye(4)
    world[2, 3] = z
    return Scene(instances=[Instance(q.with_(material=0), world)], materials=[material],
                 images=[ImageData(b"", "image/png", f"im{i}", im) for i, im in enumerate(images)])


FRONT = render.Camera(eye=(0.0, 0.0, 3.0), ortho=0.6)


def _front(**kw):
    return _settings(camera=FRONT, size=(64, 64), **kw)


def _cols(res):
    """Covered-pixel mean colour of the image's left and right thirds (away from the seam)."""
    w = res.pixels.shape[1]
    return res.pixels[:, 4: w // 3, :3], res.pixels[:, 2 * w // 3: w - 4, :3]


def test_emission_adds_light_only_where_its_texture_says(renderer):
    tex = _halves((0, 0, 0), (255, 255, 255))
    plain = _quad_scene(Material(roughness=0.7), [tex])
    glowing = _quad_scene(Material(roughness=0.7, emissive=(1.0, 0.5, 0.25), emissive_texture=TextureRef(0),
                                   emissive_strength=2.0), [tex])
    a, b = renderer.render(plain, _front()), renderer.render(glowing, _front())
    (al, ar), (bl, br) = _cols(a), _cols(b)
    np.testing.assert_array_equal(al, bl)  # black texels: nothing added
    np.testing.assert_allclose(br - ar, np.broadcast_to([2.0, 1.0, 0.5], ar.shape), atol=1e-5)  # factor x strength


def test_occlusion_darkens_only_the_environment_where_its_texture_says(renderer, furnace):
    tex = _halves((0,), (255,))[..., :1]
    mat = Material(roughness=0.7, base_color=(0.8, 0.8, 0.8, 1.0))
    occluded = Material(roughness=0.7, base_color=(0.8, 0.8, 0.8, 1.0), occlusion_texture=TextureRef(0, scale=0.75))
    light = [Light(vector=(0.0, 0.3, 1.0), intensity=2.0)]
    a = renderer.render(_quad_scene(mat, [tex]), _front(environment=furnace, lights=light))
    b = renderer.render(_quad_scene(occluded, [tex]), _front(environment=furnace, lights=light))
    direct = renderer.render(_quad_scene(mat, [tex]), _front(lights=light))
    (al, ar), (bl, br), (dl, _) = _cols(a), _cols(b), _cols(direct)
    np.testing.assert_array_equal(ar, br)  # occlusion 1: unchanged
    # occlusion 0 at strength 0.75: the environment's share is 1 - 0.75 of what it was; direct light stays
    np.testing.assert_allclose(bl - dl, (al - dl) * 0.25, atol=1e-4)


@pytest.mark.parametrize("mode", ["OPAQUE", "MASK", "BLEND"])
def test_alpha_modes(renderer, mode):
    tex = _halves((200, 200, 200, 0), (200, 200, 200, 255))
    mat = Material(roughness=0.7, base_color_texture=TextureRef(0), alpha_mode=mode,
                   base_color=(1.0, 1.0, 1.0, 0.5 if mode == "BLEND" else 1.0))
    res = renderer.render(_quad_scene(mat, [tex]), _front(output="srgb8", background=(0.0, 0.0, 1.0)))
    alone = renderer.render(_quad_scene(mat, [tex]), _front(output="srgb8"))  # over nothing: straight alpha
    left, right = res.mask[:, 4:20], res.mask[:, 44:60]
    assert right.all() and (res.pixels[..., 3] == 255).all()  # over a colour: opaque everywhere
    if mode == "OPAQUE":
        assert left.all()
    elif mode == "MASK":
        assert not left.any()
        assert (res.pixels[:, 4:20, :3] == (0, 0, 255)).all()  # the background shows through
    else:
        assert not left.any()  # alpha 0 x 0.5: nothing
        a = alone.pixels[:, 44:60]
        assert (a[..., 3] == 128).all() or (a[..., 3] == 127).all()
        # straight alpha: the colour is the surface's own; composited as PNG says, it is the blue render
        over = a[..., :3] * (a[..., 3:] / 255.0) + np.array([0, 0, 255]) * (1 - a[..., 3:] / 255.0)
        assert np.abs(over - res.pixels[:, 44:60, :3]).max() <= 1.0


def test_blended_surfaces_are_drawn_back_to_front(renderer):
    """Two half-transparent quads, listed in either order: the same picture, the near one over the far one."""
    red = Material(base_color=(1, 0, 0, 0.5), alpha_mode="BLEND", emissive=(1, 0, 0), roughness=1.0)
    green = Material(base_color=(0, 1, 0, 0.5), alpha_mode="BLEND", emissive=(0, 1, 0), roughness=1.0)
    near, far = plane(1.4, 1.4).with_(material=0), plane(1.4, 1.4).with_(material=1)
    t_near, t_far = np.eye(4), np.eye(4)
    t_near[2, 3] = 0.5
    out = []
    for order in ((near, far), (far, near)):
        inst = [Instance(m, t_near if m is near else t_far) for m in order]
        sc = Scene(instances=inst, materials=[red, green])
        out.append(renderer.render(sc, _front(output="srgb8", lights=[], tone_mapping="none")).pixels)
    np.testing.assert_array_equal(out[0], out[1])
    # green over nothing: 0.5 G, alpha 0.5; red over that: 0.5 R + 0.5 (0.5 G), alpha 0.75, blended as sRGB
    # values (as three.js does); written with straight alpha, the colour is that over 0.75
    assert np.abs(out[0][32, 32].astype(int) - [170, 85, 0, 191]).max() <= 1
    black = renderer.render(sc, _front(output="srgb8", lights=[], tone_mapping="none", background=(0, 0, 0))).pixels
    assert np.abs(black[32, 32].astype(int) - [128, 64, 0, 255]).max() <= 1  # composited over black


def test_texcoord_1_is_used_where_the_material_says(renderer):
    tex = _halves((0, 0, 0), (255, 255, 255))
    mirrored = lambda uv: np.stack([1 - uv[:, 0], uv[:, 1]], 1)  # noqa: E731
    for texcoord, bright in ((0, "right"), (1, "left")):
        mat = Material(roughness=1.0, emissive=(1, 1, 1), emissive_texture=TextureRef(0, texcoord=texcoord))
        res = renderer.render(_quad_scene(mat, [tex], uv1=mirrored), _front(lights=[]))
        left, right = _cols(res)
        lit, dark = (right, left) if bright == "right" else (left, right)
        assert np.allclose(lit, 1.0, atol=1e-4) and np.allclose(dark, 0.0, atol=1e-6)


def test_vertex_colours_multiply_the_base_colour(renderer):
    q = plane(1.4, 1.4)
    q = q.with_(colors=np.tile([1.0, 0.0, 0.0, 1.0], (len(q.positions), 1)).astype(np.float32), material=0)
    sc = Scene(instances=[Instance(q, np.eye(4))], materials=[Material(roughness=1.0)])
    res = renderer.render(sc, _front())
    rgb = res.pixels[res.mask][:, :3]
    assert rgb[:, 0].min() > 0.1
    assert rgb[:, 1:].max() < 0.05 * rgb[:, 0].min() + 0.02  # only the specular lobe is left in G and B


def test_metallic_roughness_texture_channels(renderer):
    """B is metalness, G roughness: a rough dielectric half and a metal half read from one texture."""
    tex = _halves((0, 255, 0), (0, 140, 255))  # left: roughness 1, metalness 0; right: roughness 140/255, metal
    base = (0.9, 0.6, 0.2)
    mat = Material(base_color=(*base, 1.0), metallic=1.0, roughness=1.0, metallic_roughness_texture=TextureRef(0))
    light = Light(vector=(0.0, 0.0, 1.0), intensity=1.0)
    res = renderer.render(_quad_scene(mat, [tex]), _front(lights=[light]))
    y, x = np.mgrid[0:64, 0:64]
    p = np.stack([(x + 0.5) / 64 * 1.2 - 0.6, 0.6 - (y + 0.5) / 64 * 1.2, np.zeros(x.shape)], -1)
    v = np.array(FRONT.eye) - p
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    n = np.broadcast_to([0.0, 0.0, 1.0], v.shape)
    for cols, (m, r) in ((slice(4, 21), (0.0, 1.0)), (slice(43, 60), (1.0, 140 / 255))):
        d, sp = pbr.brdf_lobes(n[:, cols], v[:, cols], n[:, cols], base, m, r)
        np.testing.assert_allclose(res.pixels[:, cols, :3], d + sp, rtol=0.01)


# ------------------------------------------------------------------ punctual lights
def test_spot_light_cone(renderer):
    """KHR_lights_punctual's spot: full strength inside the inner cone, nothing outside the outer one."""
    spot = Light(kind="spot", vector=(0.0, 0.0, 1.0), direction=(0.0, 0.0, -1.0), intensity=1.0,
                 inner_cone=np.radians(10), outer_cone=np.radians(20))
    point = Light(kind="point", vector=(0.0, 0.0, 1.0), intensity=1.0)
    sc = Scene(instances=[Instance(plane(1.2, 1.2).with_(material=0), np.eye(4))], materials=[Material(roughness=1)])
    cam = render.Camera(eye=(0.0, 0.0, 3.0), ortho=0.6)
    s = render.RenderSettings(size=(121, 121), camera=cam, shading="pbr", environment=None, output="linear",
                              samples=1, lights=[spot])
    a = renderer.render(sc, s).pixels[..., 0]
    s.lights = [point]
    b = renderer.render(sc, s).pixels[..., 0]
    y, x = np.mgrid[0:121, 0:121]
    r = np.hypot(x - 60, y - 60) / 60 * 0.6  # world units from the axis, on the plane 1 below the light
    angle = np.degrees(np.arctan(r))
    inner, outer = angle < 9, (angle > 21) & (angle < 30)
    np.testing.assert_allclose(a[inner], b[inner], rtol=1e-4)
    assert np.abs(a[outer]).max() == 0.0


def test_lights_round_trip_through_gltf(tmp_path):
    from normalkit.io.gltf import read_gltf, write_gltf

    lights = [Light(kind="directional", vector=(0.0, 0.6, 0.8), intensity=3.0, name="sun"),
              Light(kind="point", vector=(1.0, 2.0, 3.0), color=(1.0, 0.5, 0.25), intensity=40.0, range=9.0),
              Light(kind="spot", vector=(0.0, 3.0, 0.0), direction=(0.0, -1.0, 0.0), intensity=20.0,
                    inner_cone=0.2, outer_cone=0.5)]
    sc = Scene(instances=[Instance(plane(1, 1).with_(material=0), np.eye(4))], materials=[Material()],
               lights=lights)
    write_gltf(tmp_path / "lit.glb", sc)
    back = read_gltf(tmp_path / "lit.glb").lights
    assert [lt.kind for lt in back] == ["directional", "point", "spot"]
    for a, b in zip(lights, back, strict=True):
        assert np.allclose(a.color, b.color) and a.intensity == pytest.approx(b.intensity)
        assert a.range == b.range and a.inner_cone == pytest.approx(b.inner_cone)
        if a.kind == "directional":
            assert np.allclose(np.asarray(a.vector) / np.linalg.norm(a.vector), b.vector, atol=1e-6)
        else:
            assert np.allclose(a.vector, b.vector, atol=1e-6)
        if a.kind == "spot":
            assert np.allclose(a.direction, b.direction, atol=1e-6)


def test_a_pbr_scene_written_here_passes_the_khronos_validator(tmp_path, gltf_validator):
    """Every material field, texture transforms, emissive strength, vertex colours and lights, as the validator
    reads them: no error, no warning (an undeclared extension would be one)."""
    from normalkit.io.gltf import read_gltf, write_gltf

    q = plane(1, 1)
    q = q.with_(material=0, colors=np.ones((len(q.positions), 4), np.float32))
    tex = ImageData(b"", "image/png", "t", np.full((4, 4, 3), 128, np.uint8))
    moved = TextureRef(0, offset=(0.5, 0.0), rotation=0.3, uv_scale=(2.0, 2.0))
    mat = Material(base_color_texture=moved, metallic_roughness_texture=TextureRef(0),
                   occlusion_texture=TextureRef(0, scale=0.5), emissive=(1.0, 0.5, 0.0), emissive_texture=TextureRef(0),
                   emissive_strength=3.0, alpha_mode="MASK", alpha_cutoff=0.3, metallic=0.2, roughness=0.7)
    lights = [Light(kind="spot", vector=(0.0, 2.0, 1.0), direction=(0.0, -1.0, 0.0), range=8.0, inner_cone=0.1,
                    outer_cone=0.4), Light(kind="directional", vector=(0.3, 1.0, 0.2), intensity=3.0)]
    out = write_gltf(tmp_path / "pbr.glb", Scene(instances=[Instance(q, np.eye(4))], materials=[mat], images=[tex],
                                                  lights=lights))
    report = gltf_validator(out)
    assert report["errors"] == 0 and report["warnings"] == 0, report["messages"][:5]
    back = read_gltf(out).materials[0]
    assert back.base_color_texture is not None and back.base_color_texture.rotation == pytest.approx(0.3)
    assert (back.emissive_strength, back.alpha_mode, back.alpha_cutoff) == (3.0, "MASK", pytest.approx(0.3))
    assert back.occlusion_texture is not None and back.occlusion_texture.scale == 0.5  # its strength
    assert (back.occlusion_texture.slot, back.base_color_texture.slot) == ("occlusionTexture", "baseColorTexture")


def test_the_command_line_offers_the_renderers_choices():
    """--shading, --normals and --tone-mapping are spelled in the CLI (it does not import the renderer at start-up):
    they must be the renderer's own."""
    from normalkit.cli import command_parser

    actions = {a.dest: a for a in command_parser("render")._actions}
    assert tuple(actions["normals"].choices) == render.NORMALS
    assert tuple(actions["tone_mapping"].choices) == render.TONE_MAPPINGS
    assert set(actions["aov"].choices) <= set(render.AOVS)
    for name in render.SHADINGS:
        assert actions["shading"].type(name) == name


def test_meshes_keep_vertex_colours_through_gltf(tmp_path):
    from normalkit.io.gltf import read_gltf, write_gltf

    q = plane(1, 1)
    colours = np.random.default_rng(0).random((len(q.positions), 4)).astype(np.float32)
    sc = Scene(instances=[Instance(q.with_(material=0, colors=colours), np.eye(4))], materials=[Material()])
    write_gltf(tmp_path / "c.glb", sc)
    assert np.array_equal(read_gltf(tmp_path / "c.glb").instances[0].mesh.colors, colours)


# ------------------------------------------------------------------ the command line
def _run(*argv):
    import io

    from normalkit.cli import main

    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def test_render_uses_pbr_for_gltf_and_phong_for_the_lecture_scenes(tmp_path, asset):
    code, out, err = _run("render", str(asset("NormalTangentMirrorTest.glb")), "-o", str(tmp_path / "a.png"),
                          "--size", "64x48")
    assert code == 0, err
    assert "pbr" in out
    code, out, err = _run("render", "rocks-sphere", "-o", str(tmp_path / "b.png"), "--size", "64x48")
    assert code == 0 and "phong" in out


def test_render_names_unsupported_extensions(tmp_path, asset):
    """SheenChair (Wayfair) uses KHR_materials_sheen and KHR_materials_variants: both are named, once."""
    code, _, err = _run("render", str(asset("SheenChair.glb")), "-o", str(tmp_path / "c.png"), "--size", "64x48")
    assert code == 0, err
    notes = [line for line in err.splitlines() if "unsupported" in line]
    assert len(notes) == 1 and "KHR_materials_sheen" in notes[0] and "KHR_materials_variants" in notes[0]
    code, out, _ = _run("info", str(asset("SheenChair.glb")), "--json")
    import json

    info = json.loads(out)
    assert set(info["unsupported_extensions"]) == {"KHR_materials_sheen", "KHR_materials_variants"}
    assert info["materials"][0]["unsupported"] == ["KHR_materials_sheen"]


@pytest.mark.parametrize("argv, words", [
    (["--shading", "flat"], ["--normals flat"]),
    (["--shading", "toon"], ["--shading", "pbr or phong"]),
    (["--environment", "missing.hdr"], ["missing.hdr", "no such file"]),
    (["--environment", "sky.png"], ["sky.png", ".hdr or .exr"]),
    (["--exposure", "nan"], ["--exposure"]),
    (["--tone-mapping", "filmic"], ["--tone-mapping"]),
    (["--background", "not-a-colour"], ["--background", "CSS colour"]),
    (["--samples", "0"], ["--samples"]),
])
def test_render_refuses_bad_lighting_options(tmp_path, argv, words):
    out = tmp_path / "o.png"
    code, _, err = _run("render", "rocks-sphere", "-o", str(out), *argv)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert all(w in err for w in words), err
    assert not out.exists()


def test_environment_files(tmp_path, renderer):
    """An equirectangular .exr lights the model; one of the wrong shape or with negative radiance is refused."""
    from normalkit.environment import read_environment, studio_environment
    from normalkit.io import write_image

    env = studio_environment(64)
    path = write_image(tmp_path / "studio.exr", env)
    np.testing.assert_allclose(read_environment(path), env, rtol=1e-3)  # half floats in the file
    code, _, err = _run("render", "rocks-sphere", "-o", str(tmp_path / "e.png"), "--shading", "pbr",
                        "--environment", str(path), "--size", "64x48")
    assert code == 0, err
    bad = write_image(tmp_path / "square.exr", np.ones((32, 32, 3), np.float32))
    code, _, err = _run("render", "rocks-sphere", "-o", str(tmp_path / "f.png"), "--environment", str(bad))
    assert code == 2 and "twice as wide" in err
    neg = write_image(tmp_path / "neg.exr", -np.ones((16, 32, 3), np.float32))
    code, _, err = _run("render", "rocks-sphere", "-o", str(tmp_path / "g.png"), "--environment", str(neg))
    assert code == 2 and "negative" in err


def test_environment_hdr_files(tmp_path):
    """Radiance .hdr through OpenCV's decoder; a lying header is refused before decoding."""
    import cv2

    from normalkit.environment import read_environment
    from normalkit.errors import NormalkitError

    env = np.random.default_rng(1).random((16, 32, 3)).astype(np.float32) * 4
    path = tmp_path / "sky.hdr"
    assert cv2.imwrite(str(path), env[..., ::-1])
    back = read_environment(path)
    # RGBE: 8 bits of mantissa under one exponent shared by the three channels
    assert (np.abs(back - env) <= env.max(-1, keepdims=True) / 64).all()
    blob = path.read_bytes().replace(b"-Y 16 +X 32", b"-Y 900000 +X 1800000")
    (tmp_path / "huge.hdr").write_bytes(blob)
    with pytest.raises(NormalkitError, match="huge.hdr"):
        read_environment(tmp_path / "huge.hdr")
    (tmp_path / "junk.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n\x00\x01")
    with pytest.raises(NormalkitError, match="junk.hdr"):
        read_environment(tmp_path / "junk.hdr")


@pytest.mark.parametrize("shape", [(24, 48), (300, 600)])
def test_environments_of_any_size_prefilter_to_the_same_chain(shape):
    """Level sizes are fixed (256 x 128 halving), whatever the map's size; a uniform map stays uniform."""
    from normalkit.environment import BASE_SIZE, LEVELS

    pre = prefilter(np.full((*shape, 3), 0.5, np.float32))
    assert [lv.shape[:2] for lv in pre.levels] == [(BASE_SIZE[1] >> k, BASE_SIZE[0] >> k) for k in range(LEVELS)]
    for lv in pre.levels:
        np.testing.assert_allclose(lv, 0.5, rtol=1e-5)
    assert pre.sh[0] * 0.282095 == pytest.approx(0.5, rel=1e-4)


@pytest.mark.parametrize("normals", render.NORMALS)
def test_both_lighting_models_share_the_normal(renderer, normals):
    """flat, vertex, world-space and mapped normals are the same in both paths; only the lighting differs."""
    from normalkit import scenes

    sc = scenes.builtin("rocks-sphere")
    cam = render.Camera(eye=(0.0, 0.3, 3.2))
    a = renderer.render(sc, render.RenderSettings(size=(96, 96), camera=cam, normals=normals, aov="normal"))
    b = renderer.render(sc, render.RenderSettings(size=(96, 96), camera=cam, normals=normals, aov="normal",
                                                  shading="pbr"))
    assert np.array_equal(a.pixels, b.pixels)
    phong = renderer.render(sc, render.RenderSettings(size=(96, 96), camera=cam, normals=normals)).pixels
    pbr_ = renderer.render(sc, render.RenderSettings(size=(96, 96), camera=cam, normals=normals, shading="pbr")).pixels
    assert np.abs(phong.astype(int) - pbr_.astype(int)).mean() > 2


def test_prefiltering_by_fft_is_the_direct_sum():
    """Each prefiltered texel is the sum over every source texel of L D(h) n.l dw (normalised): the FFT route
    against that double sum written out, on a random map."""
    from normalkit.environment import _prefilter_level, directions

    rng = np.random.default_rng(5)
    src = rng.random((32, 64, 3)) * 3
    for width, height, rough in ((32, 16, 0.25), (16, 8, 0.75), (64, 32, 0.5)):
        ld, lw = directions(32, 64)
        nd, _ = directions(height, width)
        c = nd.reshape(-1, 3) @ ld.reshape(-1, 3).T
        alpha = max(rough, pbr.MIN_ROUGHNESS) ** 2
        w = np.where(c > 0, pbr.d_ggx(alpha, np.sqrt(np.clip((1 + c) / 2, 0, 1))) * c, 0.0) * lw.reshape(-1)
        want = (w @ src.reshape(-1, 3)) / w.sum(1, keepdims=True)
        np.testing.assert_allclose(_prefilter_level(src, width, height, rough).reshape(-1, 3), want, rtol=1e-10)


def test_an_environment_is_prefiltered_once_per_renderer(renderer, monkeypatch):
    from normalkit import environment

    calls = []
    real = environment.prefilter
    monkeypatch.setattr(environment, "prefilter", lambda *a, **k: calls.append(1) or real(*a, **k))
    env = environment.studio_environment(64)
    sc = _sphere(Material(metallic=1.0, roughness=0.2))
    for _ in range(3):
        renderer.render(sc, _settings(environment=env))
    assert len(calls) == 1


@pytest.mark.parametrize("roughness", [0.05, 0.3, 0.6, 1.0])
@pytest.mark.parametrize("metallic", [0.0, 1.0])
def test_white_furnace_with_energy_compensation_reads_one(renderer, furnace, metallic, roughness):
    """--energy-compensation gives back what single scattering loses: white in a white furnace reads 1 at every
    roughness, metal and dielectric (without it a metal at roughness 1 keeps only its single-scattering albedo)."""
    sc = _sphere(Material(metallic=metallic, roughness=roughness))
    res = renderer.render(sc, _settings(environment=furnace, lights=[], energy_compensation=True))
    rgb = res.pixels[res.mask][:, :3]
    assert 0.99 <= np.median(rgb) <= 1.01 and np.percentile(rgb, 1) >= 0.97 and rgb.max() <= 1.02, \
        (np.median(rgb), np.percentile(rgb, 1), rgb.max())
    if metallic == 1.0 and roughness == 1.0:
        plain = renderer.render(sc, _settings(environment=furnace, lights=[]))
        lost = float(np.median(plain.pixels[plain.mask][:, 0]))
        assert lost < 0.5 and abs(lost - float(pbr.directional_albedo(0.8, (1, 1, 1), 1.0, 1.0)[0])) < 0.1


def test_energy_compensation_under_a_light_is_the_numpy_twins_factor(renderer):
    """Under one directional light the specular lobe is scaled by the twin's 1 + f0 (1 / E - 1) (E by quadrature
    in normalkit.pbr, from the split-sum table in the shader): texel by texel at a few n.v."""
    sc = _sphere(Material(base_color=(0.9, 0.6, 0.3, 1.0), metallic=1.0, roughness=0.8))
    on = renderer.render(sc, _settings(aov="specular", energy_compensation=True))
    off = renderer.render(sc, _settings(aov="specular"))
    n = renderer.render(sc, _settings(aov="normal"))
    sel = on.mask & off.mask & n.mask & (off.pixels[..., 0] > 1e-3)
    normal = n.pixels[..., :3][sel]
    v = np.array(ORTHO.eye) - normal  # the shader's view vector: to the eye from the point (the unit sphere's n)
    nv = (normal * v).sum(1) / np.linalg.norm(v, axis=1)
    ratio = on.pixels[..., :3][sel] / off.pixels[..., :3][sel]
    for target in (0.3, 0.6, 0.9):
        k = np.argmin(np.abs(nv - target))
        want = pbr.energy_compensation((0.9, 0.6, 0.3), float(nv[k]), 0.8)
        np.testing.assert_allclose(ratio[k], want, rtol=0.02)
