"""The baker's other maps against closed forms: AO beside a wall and inside a bowl, bent normals, thickness of a
slab, curvature of a sphere and a cylinder, height of a known displacement, object space by the frame rule,
IDs by name and bake groups by name (normalkit.bake.maps)."""

import numpy as np
import pytest

from normalkit.bake import MapSettings, bake_normals, rasterize_uv
from normalkit.bake.core import sample_surface
from normalkit.bake.examples import bumpy_sphere_pair
from normalkit.bake.maps import id_colour, match_key
from normalkit.frame import perturb_normal
from normalkit.mesh import Mesh, plane, uv_sphere, vertex_normals

pytest.importorskip("embreex")


def rect(x0, x1, y0, y1, z=0.0, segments=(1, 1), name=""):
    """A plane facing +Z over [x0, x1] x [y0, y1] whose UVs span [0, 1]: u = (x - x0) / (x1 - x0),
    v = (y1 - y) / (y1 - y0)."""
    p = plane(x1 - x0, y1 - y0, segments=segments)
    pos = p.positions + np.array([(x0 + x1) / 2, (y0 + y1) / 2, z], np.float32)
    return p.with_(positions=pos, name=name)


def texel_xy(size, x0, x1, y0, y1):
    """Texel centres of a rect's map in scene coordinates: (x (W,), y (H,))."""
    c = (np.arange(size) + 0.5) / size
    return x0 + c * (x1 - x0), y1 - c * (y1 - y0)


def quad(a, b, c, d, name=""):
    pos = np.array([a, b, c, d], np.float32)
    return Mesh(positions=pos, faces=np.array([[0, 1, 2], [0, 2, 3]]), name=name)


def wall_scene(height=2.0, width=3.0):
    """A floor z = 0 for x in [0, 3] and a wall x = 0 of the given height facing +X."""
    floor = quad((0, -width, 0), (3, -width, 0), (3, width, 0), (0, width, 0), name="floor")
    wall = quad((0, -width, 0), (0, width, 0), (0, width, height), (0, -width, height), name="wall")
    return [floor, wall]


def ao_beside_wall(d, distance):
    """Closed form: cosine-weighted rays project to a uniform disk (Malley), the wall blocks x < -d / D."""
    a = np.clip(d / distance, 0, 1)
    return 1 - (np.arccos(a) - a * np.sqrt(1 - a * a)) / np.pi


X0, X1, Y0, Y1 = 0.05, 1.45, -0.2, 0.2


def bake_wall(rays, distance=1.0, size=48, maps=("ao",), **scene):
    low = rect(X0, X1, Y0, Y1)
    res = bake_normals(wall_scene(**scene), low, size=size, extrusion=0.05, max_distance=0.05, padding=0,
                       maps=MapSettings(maps=maps, rays=rays, ao_distance=distance))
    return res, texel_xy(size, X0, X1, Y0, Y1)


def test_ao_beside_a_wall_is_the_closed_form_and_converges_with_rays():
    errors = {}
    for rays in (16, 256):
        res, (x, _) = bake_wall(rays)
        truth = ao_beside_wall(x, 1.0)[None, :]
        errors[rays] = np.abs(res.maps["ao"][..., 0] - truth)
    assert errors[256].mean() < 0.004 and errors[256].max() < 0.02, errors[256].max()
    assert errors[16].mean() > 2 * errors[256].mean()
    assert res.maps["ao"][:, -1, 0].min() == 1.0  # beyond the ray distance the wall does not occlude


def test_ao_inside_a_bowl_is_one_half_everywhere():
    """From any point inside a sphere, the cosine-weighted view of a region is its share of the sphere's area
    (the sphere's form factor), so the opening of a hemispherical bowl is seen as exactly 1/2 of the sky."""
    s = uv_sphere(64, 128, radius=1.0)
    keep = (s.positions[s.faces][..., 1] <= 1e-6).all(axis=1)  # the lower half (poles on +-Y)
    bowl = Mesh(positions=s.positions, faces=s.faces[keep][:, ::-1], normals=-s.normals, uvs=s.uvs)
    low = bowl.with_(uvs=[np.stack([s.uvs[0][:, 0], (s.uvs[0][:, 1] - 0.5) * 2], -1)])
    res = bake_normals(bowl, low, size=64, extrusion=0.01, max_distance=0.01, padding=0,
                       maps=MapSettings(maps=("ao", "curvature"), rays=256, ao_distance=10.0))
    inside = res.inside & (np.arange(64)[:, None] < 60)  # away from the pole row's tiny triangles
    ao = res.maps["ao"][..., 0][inside]
    assert abs(ao.mean() - 0.5) < 0.01 and np.abs(ao - 0.5).max() < 0.06, (ao.mean(), np.abs(ao - 0.5).max())
    # seen from inside, a sphere of radius 1 is concave: H = -1
    assert np.median(res.maps["curvature"][..., 0][inside]) == pytest.approx(-1.0, abs=0.02)


def test_bent_normals_beside_a_tall_wall_lean_away_by_atan_2_over_pi():
    """With the wall blocking the half-space toward it, the unoccluded rays' mean direction is
    (4 / (3 pi), 0, 2 / 3) (a half disk of Malley's method): 32.48 degrees from the normal, away from the wall."""
    res, _ = bake_wall(256, distance=1e3, maps=("ao", "bent_normals"), height=2e3, width=2e3)
    m = res.maps["bent_normals"][res.inside]
    tilt = np.degrees(np.arctan2(m[:, 0], m[:, 2]))
    assert abs(np.median(tilt) - np.degrees(np.arctan(2 / np.pi))) < 0.5 and np.abs(m[:, 1]).max() < 0.03
    assert abs(res.maps["ao"][res.inside].mean() - 0.5) < 0.01
    open_sky = bake_normals(wall_scene()[0], rect(X0, X1, Y0, Y1), size=16, extrusion=0.05, max_distance=0.05,
                            maps=MapSettings(maps=("bent_normals",), rays=1024))
    assert np.allclose(open_sky.maps["bent_normals"][open_sky.inside], [0, 0, 1], atol=0.01)


def test_thickness_of_a_slab_is_the_closed_form():
    """Rays into a slab of width w reach the far side after w / cos(theta); capped at D and averaged over the
    cosine-weighted hemisphere: E[min(w / cos, D)] / D = 2a - a^2 with a = w / D."""
    import trimesh

    for w in (0.2, 0.5):
        box = trimesh.creation.box(extents=(6, 6, w))
        slab = Mesh(positions=np.asarray(box.vertices) - [0, 0, w / 2], faces=np.asarray(box.faces), name="slab")
        res = bake_normals(slab, rect(-0.5, 0.5, -0.5, 0.5), size=16, extrusion=0.05, max_distance=0.05,
                           maps=MapSettings(maps=("thickness",), rays=256, thickness_distance=1.0))
        a = w / 1.0
        assert np.abs(res.maps["thickness"][res.inside] - (2 * a - a * a)).max() < 0.01


def test_curvature_of_a_sphere_is_one_over_r_and_of_a_cylinder_half_that():
    import trimesh

    r = 0.5
    ico = trimesh.creation.icosphere(subdivisions=5, radius=r)
    high = Mesh(positions=ico.vertices, faces=ico.faces, normals=ico.vertices / r)
    low = uv_sphere(12, 24, radius=r)
    res = bake_normals(high, low, size=64, extrusion=0.05, max_distance=0.05,
                       maps=MapSettings(maps=("curvature",)))
    h = res.maps["curvature"][..., 0][res.inside]
    assert np.abs(h - 1 / r).max() < 0.02 / r, (h.min(), h.max())

    def cylinder(segments, rows, radius=r, length=2.0):
        th = np.linspace(0, 2 * np.pi, segments + 1)
        z = np.linspace(-length / 2, length / 2, rows + 1)
        gt, gz = np.meshgrid(th, z)
        pos = np.stack([radius * np.cos(gt), radius * np.sin(gt), gz], -1).reshape(-1, 3)
        nrm = np.stack([np.cos(gt), np.sin(gt), np.zeros_like(gt)], -1).reshape(-1, 3)
        uv = np.stack([gt / (2 * np.pi), (gz + length / 2) / length], -1).reshape(-1, 2)
        idx = np.arange(len(pos)).reshape(rows + 1, segments + 1)
        a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
        faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
        return Mesh(positions=pos, faces=faces, normals=nrm, uvs=[uv])

    res = bake_normals(cylinder(256, 128), cylinder(24, 4), size=64, extrusion=0.05, max_distance=0.05,
                       maps=MapSettings(maps=("curvature",)))
    h = res.maps["curvature"][8:-8, :, 0][res.inside[8:-8]]  # away from the open ends
    assert np.abs(h - 1 / (2 * r)).max() < 0.02 / r, (h.min(), h.max())


def test_height_of_a_known_displacement_within_one_16_bit_step():
    n = 800
    xs = np.linspace(-1, 1, n + 1)
    gx, gy = np.meshgrid(xs, xs)

    def f(x, y):
        return 0.04 * np.sin(np.pi * x) * np.cos(np.pi * y / 2)

    pos = np.stack([gx, gy, f(gx, gy)], -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    high = Mesh(positions=pos, faces=faces, normals=vertex_normals(pos, faces))
    size = 96
    res = bake_normals(high, rect(-0.9, 0.9, -0.9, 0.9), size=size, extrusion=0.1, max_distance=0.1,
                       maps=MapSettings(maps=("height",)))
    x, y = texel_xy(size, -0.9, 0.9, -0.9, 0.9)
    truth = f(x[None, :], y[:, None])
    step = 2 * np.abs(truth).max() / 65535
    assert np.abs(res.maps["height"][..., 0] - truth).max() < step
    assert res.report.maps["height"]["max"] == pytest.approx(truth.max(), abs=step)


def test_object_space_normals_are_the_tangent_bake_through_the_frame_rule():
    high, low = bumpy_sphere_pair()
    res = bake_normals(high, low, size=128, extrusion=0.1, max_distance=0.2,
                       maps=MapSettings(maps=("object_normals",)))
    tri, bary, inside, _ = rasterize_uv(res.low.uvs[0], res.low.faces, 128, 128)
    s = sample_surface(res.low, tri[inside], bary[inside], extrusion=0.1, max_distance=0.2)
    world = perturb_normal(s.vn, s.vt, s.w, res.normals[inside].astype(np.float64))
    obj = res.maps["object_normals"][inside].astype(np.float64)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(world, obj), axis=1), np.einsum("nc,nc->n", world, obj)))
    assert angle.max() < 1e-4  # float32 storage
    spread = np.degrees(np.arccos(np.clip(obj @ [0, 1, 0], -1, 1)))
    assert spread.min() < 20 and spread.max() > 160  # object space: the sphere's normals point every way


def bumps(x0, x1, z=0.0, name=""):
    """A bumpy heightfield over [x0, x1] x [-1, 1] at height z."""
    n = 120
    gx, gy = np.meshgrid(np.linspace(x0, x1, n + 1), np.linspace(-1, 1, n + 1))
    h = z + 0.03 * np.sin(8 * gx) * np.sin(8 * gy)
    pos = np.stack([gx, gy, h], -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return Mesh(positions=pos, faces=faces, normals=vertex_normals(pos, faces), name=name)


def test_matching_by_name_stops_a_neighbour_bleeding_into_a_part():
    """Part b's high-poly floats 0.05 above part a, within a's ray reach: a naive bake of the pair shows b's flat
    surface in a's map; with match_names a takes rays from a_high only and equals a baked alone."""
    a_high, b_high = bumps(-1, 1, name="a_high"), rect(-1, 1, -1, 1, z=0.05, segments=(4, 4), name="b_high")
    uv_a, uv_b = rect(-1, 1, -1, 1, name="a_low"), rect(-1, 1, -1, 1, z=0.05, name="b_low")
    uv_a = uv_a.with_(uvs=[uv_a.uvs[0] * [0.45, 1]])
    uv_b = uv_b.with_(uvs=[uv_b.uvs[0] * [0.45, 1] + [0.55, 0]])
    kw = {"size": 64, "extrusion": 0.1, "max_distance": 0.1, "padding": 0}
    alone = bake_normals([a_high], [uv_a], **kw).normals
    naive = bake_normals([a_high, b_high], [uv_a, uv_b], **kw).normals
    matched = bake_normals([a_high, b_high], [uv_a, uv_b], match_names=True, **kw)
    left = alone[:, :28]
    assert np.abs(naive[:, :28] - left).max() > 0.1  # the bleed: b's flat normals in a's half
    assert np.abs(matched.normals[:, :28] - left).max() < 1e-6
    assert np.allclose(matched.normals[matched.inside][:, 2], 1.0, atol=1e-5) is False  # a's bumps are there
    assert match_key("Body_Low.001") == match_key("body high") == "body"


def test_id_colours_follow_names_not_order():
    a, b = bumps(-1, 0, name="bolt_high"), bumps(0, 1, name="panel_high")
    low = rect(-1, 1, -1, 1)
    kw = {"size": 32, "extrusion": 0.1, "max_distance": 0.1, "maps": MapSettings(maps=("id",))}
    one, two = bake_normals([a, b], low, **kw), bake_normals([b, a], low, **kw)
    names1, names2 = one.report.maps["id"]["names"], two.report.maps["id"]["names"]
    c1 = np.array([id_colour(names1[int(i)]) for i in one.maps["id"][one.inside, 0]])
    c2 = np.array([id_colour(names2[int(i)]) for i in two.maps["id"][two.inside, 0]])
    assert np.array_equal(c1, c2) and len({tuple(c) for c in c1}) == 2
    assert id_colour("bolt_high") != id_colour("panel_high")


def test_ray_maps_do_not_depend_on_chunking(monkeypatch):
    import normalkit.bake.core as core
    import normalkit.bake.maps as maps

    high, low = bumpy_sphere_pair()
    kw = {"size": 64, "extrusion": 0.1, "max_distance": 0.2, "maps": MapSettings(maps=("ao", "thickness"), rays=8)}
    a = bake_normals(high, low, **kw)
    monkeypatch.setattr(core, "CHUNK", 777)
    monkeypatch.setattr(maps, "RAY_BATCH", 1000)
    b = bake_normals(high, low, **kw)
    for name in ("ao", "thickness"):
        assert np.array_equal(a.maps[name], b.maps[name])


def test_cli_writes_every_map_from_one_bake_and_says_how_to_read_them(tmp_path):
    import json

    from normalkit.io import read_image, write_gltf
    from normalkit.scene import Instance, Scene
    from normalkit.tangents import compute_tangents

    from .test_cli import run

    high, low = bumpy_sphere_pair(subdivisions=5)
    low, _ = compute_tangents(low)
    hp, lp = tmp_path / "high.glb", tmp_path / "low.glb"
    write_gltf(hp, Scene(instances=[Instance(high, np.eye(4), name="rock_high")]))
    write_gltf(lp, Scene(instances=[Instance(low, np.eye(4), name="rock_low")]))
    base = ["bake", "--high", str(hp), "--low", str(lp), "--size", "64", "--extrusion", "0.1",
            "--max-distance", "0.2", "--ao-rays", "16"]
    files = {"ao": "ao.png", "bent-normals": "bent.png", "curvature": "c.png", "thickness": "t.tif",
             "height": "h.png", "object-normals": "obj.png", "id": "id.png"}
    args = [*base, "-o", str(tmp_path / "n.png"), "--report", str(tmp_path / "r.json"), "--match-names"]
    for flag, name in files.items():
        args += [f"--{flag}", str(tmp_path / name)]
    code, text, err = run(*args)
    assert code == 0, err
    report = json.loads((tmp_path / "r.json").read_text())
    assert "wrote" in text and "ao.png (ao)" in text
    assert report["maps"]["id"]["colours"] == {"rock_high": "#{:02x}{:02x}{:02x}".format(*id_colour("rock_high"))}
    h = read_image(tmp_path / "h.png")
    assert h.pixels.dtype == np.uint16 and "scene units" in h.meta["normalkit:height"]
    scale = float(h.meta["normalkit:height"].split("* ")[1].split(",")[0])
    lo, hi = report["maps"]["height"]["min"], report["maps"]["height"]["max"]
    back = (h.pixels / 65535 - 0.5) * scale
    assert back.min() == pytest.approx(lo, abs=scale / 65535) and back.max() == pytest.approx(hi, abs=scale / 65535)
    ao = read_image(tmp_path / "ao.png").pixels
    assert ao.dtype == np.uint8 and ao.ndim == 2 and ao.max() == 255
    # what the library bakes is what the command wrote
    res = bake_normals(high, low, size=64, extrusion=0.1, max_distance=0.2,
                       maps=MapSettings(maps=("ao", "curvature"), rays=16))
    assert np.array_equal(ao, np.round(np.clip(res.maps["ao"][..., 0], 0, 1) * 255).astype(np.uint8))
    # refused before any work, with the option named, and nothing written
    for extra, word in ((["--ao", str(tmp_path / "x.dds")], "--ao"),
                        (["--height", str(tmp_path / "x.tga")], "--height"),
                        (["--ao", str(tmp_path / "y.png"), "--curvature", str(tmp_path / "y.png")], "--curvature"),
                        (["--ao", str(tmp_path / "z.png"), "--ao-rays", "0"], "--ao-rays")):
        code, _, err = run(*base, "-o", str(tmp_path / "fresh.png"), *extra)
        assert code == 2 and word in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "fresh.png").exists() and not list(tmp_path.glob("[xyz].*"))


def test_material_maps_transfer_the_high_polys_textures_through_another_uv_layout(tmp_path):
    """A high-poly plane whose base colour ramps with its u (stored as 16-bit sRGB, linear between texel centres)
    and whose roughness ramps with v, baked onto the same plane with mirrored UVs: each texel holds the high-poly's
    value at its point (u_high = 1 - u_low), times the factors and the vertex colour."""
    from normalkit.bake import merge_high
    from normalkit.bake.maps import Look
    from normalkit.shading import linear_to_srgb

    n = 64
    centres = (np.arange(n) + 0.5) / n
    ramp = np.broadcast_to(centres[None, :], (n, n))
    base = np.stack([ramp, np.ones((n, n)), np.ones((n, n))], -1)  # linear
    stored = np.round(linear_to_srgb(base) * 65535) / 65535  # what a 16-bit sRGB file holds, decoded below
    from normalkit.shading import srgb_to_linear

    mr = np.stack([np.zeros((n, n)), np.broadcast_to(centres[:, None], (n, n)), np.full((n, n), 0.5)], -1)
    high = rect(-1, 1, -1, 1, segments=(8, 8))
    high = high.with_(colors=np.tile(np.float32([1, 0.25, 1, 1]), (len(high.positions), 1)), material=0)
    look = Look(base_color=(0.5, 1, 1, 1), base_texture=srgb_to_linear(stored).astype(np.float32),
                roughness=0.8, metallic=1.0, mr_texture=mr.astype(np.float32))
    low = rect(-0.9, 0.9, -0.9, 0.9)
    low = low.with_(uvs=[np.stack([1 - low.uvs[0][:, 0], low.uvs[0][:, 1]], -1)])
    size = 32
    res = bake_normals(merge_high([high], ["stone"], [look]), low, size=size, extrusion=0.1, max_distance=0.1,
                       maps=MapSettings(maps=("albedo", "roughness", "metallic")))
    x, y = texel_xy(size, -0.9, 0.9, -0.9, 0.9)
    x = x[::-1]  # mirrored: column j of the low map lies at the mirrored x
    u_high, v_high = (x + 1) / 2, (1 - y) / 2
    albedo = res.maps["albedo"]
    inner = slice(1, -1)  # the ramp is linear between texel centres: exact away from the texture's edge
    assert np.abs(albedo[inner, inner, 0] - 0.5 * u_high[None, inner]).max() < 2e-4
    assert np.abs(albedo[..., 1] - 0.25).max() < 2e-4 and np.abs(albedo[..., 2] - 1).max() < 2e-4
    assert np.abs(res.maps["roughness"][inner, inner, 0] - 0.8 * v_high[inner, None]).max() < 1e-5
    assert np.abs(res.maps["metallic"] - 0.5).max() < 1e-6


def test_baking_a_published_model_onto_itself_gives_back_its_base_colour_texture(tmp_path, asset):
    """DamagedHelmet (Khronos sample models) baked onto itself at its texture's size: every texel's ray finds
    the same surface point, whose UV is that texel's centre, so the albedo map is the model's own base colour
    texture (sRGB decoded, sampled, encoded back)."""
    from normalkit.io import decode_image_bytes, load_scene, read_image

    from .test_cli import run

    helmet = asset("DamagedHelmet.glb")
    scene = load_scene(helmet)
    mat = scene.materials[scene.instances[0].mesh.material]
    texture = decode_image_bytes(scene.images[mat.base_color_texture.image].data)[..., :3]
    size = texture.shape[1]
    out = tmp_path / "albedo.png"
    code, _, err = run("bake", "--high", str(helmet), "--low", str(helmet), "-o", str(tmp_path / "n.png"),
                       "--size", str(size), "--extrusion", "0.002", "--max-distance", "0.002", "--albedo", str(out),
                       "--padding", "0")
    assert code == 0, err
    baked = read_image(out).pixels
    mesh = scene.instances[0].mesh  # its UVs lie in v = 1..2: the bake reads them in the tile a sampler repeats
    _, _, inside, _ = rasterize_uv(mesh.uvs[0], mesh.faces, size, texture.shape[0])
    diff = np.abs(baked.astype(int) - texture.astype(int)).max(axis=2)[inside]
    assert inside.mean() > 0.6 and (diff <= 1).mean() > 0.99, ((diff <= 1).mean(), np.percentile(diff, 99))
