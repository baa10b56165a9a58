"""The maps of the same relief beside the normal map (generate --height/--ao/--curvature/--roughness), against
closed forms: the ambient occlusion at the foot of a wall, the curvature of a sphere cap and of a cylinder, the
roughness of a tent-shaped relief; and the command's
contract (every output checked before the work, all written or none, the studio's download is the command's)."""

from __future__ import annotations

import numpy as np
import pytest

from normalkit.generate.surface import ambient_occlusion, convexity, curvature_map, roughness_map
from normalkit.io import read_image, write_image

from .conftest import periodic_height
from .test_cli import run


def wall_ao(d: float, wall: float, radius: float) -> float:
    """Cosine-weighted sky seen from flat ground at distance d from an infinitely long wall of height W, looking
    at most ``radius`` far: the directions away from the wall or past the radius see the whole sky above them
    (cos^2 of a zero horizon = 1); towards it, at angle phi from its normal, the horizon is
    tan h = W cos(phi) / d, and the integral of cos^2 h = d^2 / (d^2 + W^2 cos^2 phi) over |phi| <= phi0 is
    2 d / k * atan(d tan(phi0) / k), k = sqrt(d^2 + W^2)."""
    phi0 = np.arccos(min(1.0, d / radius))
    k = np.hypot(d, wall)
    return float((2 * np.pi - 2 * phi0 + 2 * d / k * np.arctan(d * np.tan(phi0) / k)) / (2 * np.pi))


def wall(height_texels: float, at: int = 160) -> np.ndarray:
    h = np.zeros((96, 256))
    h[:, at:] = 1.0
    return h


@pytest.mark.parametrize("d, w, radius", [(20, 40.0, 64), (8, 8.0, 32), (30, 100.0, 200), (5, 60.0, 16)])
def test_ao_at_the_foot_of_a_wall_is_the_closed_form(d, w, radius):
    ao = float(ambient_occlusion(wall(w), strength=w, radius=radius, directions=64, edges="clamp")[48, 160 - d])
    # the wall's face is a bilinear ramp from d - 1 to d texels away and the horizon steps are whole texels (a hit
    # up to one step past the face), so the wall the kernel sees stands between d - 1 and d + 1 texels away: the
    # AO lies between those closed forms (0.002 for the quadrature of 64 directions)
    lo, hi = wall_ao(d - 1, w, radius), wall_ao(d + 1, w, radius)
    assert lo - 0.002 <= ao <= hi + 0.002, (ao, lo, hi)


def test_ao_converges_with_directions_and_is_one_on_flat_ground():
    truth = wall_ao(20, 40.0, 64)
    errors = [abs(float(ambient_occlusion(wall(40.0), strength=40.0, radius=64, directions=n, edges="clamp")[48, 140])
                  - truth) for n in (8, 64)]
    assert errors[1] < errors[0] / 4
    flat = ambient_occlusion(np.full((16, 16), 0.3), strength=50.0, radius=8, directions=16)
    assert np.array_equal(flat, np.ones_like(flat))
    h = periodic_height(64, seed=3)  # a height offset changes nothing; a taller relief is more occluded
    a = ambient_occlusion(h, strength=8.0)
    assert np.allclose(a, ambient_occlusion(h + 0.25, strength=8.0), atol=1e-6)  # up to float rounding
    assert ambient_occlusion(h, strength=16.0).mean() < a.mean() < 1.0


def test_curvature_of_a_sphere_cap_is_one_over_r_and_of_a_cylinder_half_that():
    r, n = 100.0, 128
    y, x = np.mgrid[0:n, 0:n] - (n - 1) / 2
    inner = (slice(30, 98), slice(30, 98))
    cap = convexity(np.sqrt(r * r - x * x - y * y) / 100, strength=100.0, edges="clamp")
    assert np.allclose(cap[inner] * r, 1.0, atol=1e-3)
    cylinder = convexity(np.sqrt(r * r - x * x) / 100, strength=100.0, edges="clamp")
    assert np.allclose(cylinder[inner] * r, 0.5, atol=1e-3)
    bowl = convexity(-np.sqrt(r * r - x * x - y * y) / 100, strength=100.0, edges="clamp")  # a hollow
    assert np.allclose(bowl[inner] * r, -1.0, atol=1e-3)
    for blur in (0.0, 1.0):  # the smoothing leaves a sphere's curvature (it removes 8-bit terraces)
        assert np.allclose(curvature_map(np.sqrt(r * r - x * x - y * y) / 100, strength=100.0, radius=25.0,
                                         blur=blur, edges="clamp")[inner], 0.25, atol=1e-3)
    step = np.round(np.sqrt(r * r - x * x - y * y) / 100 * 255) / 255  # the same cap as 8-bit terraces
    rough = [np.abs(curvature_map(step, strength=100.0, radius=25.0, blur=b, edges="clamp")[inner] - 0.25).mean()
             for b in (0.0, 1.0)]
    assert rough[1] < rough[0] / 3
    ramp = convexity(np.tile(np.linspace(0, 1, n), (n, 1)), strength=30.0, edges="clamp")
    assert np.abs(ramp).max() < 1e-9


def tent(n: int, period: int, slope: float) -> np.ndarray:
    """A relief of ridges along y: rises and falls by ``slope`` texel units a texel, ``period`` texels apart."""
    x = np.arange(n) % period
    return np.tile(slope * np.minimum(x, period - x), (n, 1))


@pytest.mark.parametrize("slope, base", [(0.5, 0.4), (2.0, 0.2), (0.1, 0.0)])
def test_roughness_of_a_tent_relief_is_the_closed_form(slope, base):
    """Central differences of a tent are +-slope except at its ridge and its valley (0): over a window many
    periods wide the mean normal is (0, 0, ((P - 2) / sqrt(1 + s^2) + 2) / P), so r is known, the spread is
    (1 - r) / r and the roughness (base^4 + 2 (1 - r) / r)^(1/4)."""
    period, n = 16, 256
    r = ((period - 2) / np.sqrt(1 + slope * slope) + 2) / period
    want = (base ** 4 + 2 * (1 - r) / r) ** 0.25
    got = roughness_map(tent(n, period, slope) / 100, strength=100.0, radius=16.0, base=base)
    assert np.allclose(got, min(want, 1.0), atol=1e-4), (got.min(), got.max(), want)


def test_roughness_is_the_base_on_flat_and_evenly_sloped_ground_and_grows_with_relief():
    n = 96
    flat = roughness_map(np.zeros((n, n)), strength=8.0, radius=4.0, base=0.35)
    assert np.allclose(flat, 0.35, atol=1e-6)
    ramp = roughness_map(np.tile(np.linspace(0, 1, n), (n, 1)), strength=40.0, radius=4.0, base=0.35, edges="clamp")
    assert np.allclose(ramp, 0.35, atol=1e-4)  # one slope everywhere: the normals do not spread
    rough = [float(roughness_map(tent(n, 8, s), strength=1.0, radius=8.0, base=0.35).mean()) for s in (0.1, 0.4, 1.6)]
    assert 0.35 < rough[0] < rough[1] < rough[2] <= 1.0
    with pytest.raises(Exception, match="roughness_radius"):
        roughness_map(np.zeros((4, 4)), strength=1.0, radius=0.0, base=0.5)


def test_generate_writes_the_maps_of_the_same_relief(tmp_path):
    """A 16-bit grey source is the height itself: --height writes it back exactly (16-bit) or times the strength
    (texel units, float); the normal map beside the extras is the same bytes as without them."""
    h = np.round(periodic_height(64, seed=5) * 65535).astype(np.uint16)
    src = write_image(tmp_path / "h16.png", h)
    assert run("generate", str(src), "-o", str(tmp_path / "alone.png"), "--strength", "6")[0] == 0
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "n.png"), "--strength", "6",
                       "--height", str(tmp_path / "h.png"), "--ao", str(tmp_path / "ao.png"),
                       "--curvature", str(tmp_path / "c.exr"), "--ao-radius", "8",
                       "--roughness", str(tmp_path / "r.png"), "--roughness-radius", "3", "--bits", "16")
    assert code == 0, err
    assert (tmp_path / "n.png").read_bytes() != (tmp_path / "alone.png").read_bytes()  # --bits 16 applies to it
    r = read_image(tmp_path / "r.png").pixels
    want_r = roughness_map(h / 65535.0, strength=6.0, radius=3.0, base=0.4)
    assert r.dtype == np.uint16 and np.abs(r.astype(int) - np.round(want_r * 65535)).max() <= 1
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "n.png"), "--strength", "6", "--force",
                       "--height", str(tmp_path / "h.png"), "--ao", str(tmp_path / "ao.png"),
                       "--curvature", str(tmp_path / "c.exr"), "--ao-radius", "8")
    assert code == 0, err
    assert (tmp_path / "n.png").read_bytes() == (tmp_path / "alone.png").read_bytes()
    assert np.array_equal(read_image(tmp_path / "h.png").pixels, h)
    ao = read_image(tmp_path / "ao.png").pixels
    want = ambient_occlusion(h / 65535.0, strength=6.0, radius=8, directions=16)
    assert ao.dtype == np.uint8 and np.abs(ao.astype(int) - np.round(want * 255)).max() <= 1
    c = read_image(tmp_path / "c.exr").pixels
    assert np.allclose(c[..., 0] if c.ndim == 3 else c, curvature_map(h / 65535.0, strength=6.0, radius=8.0,
                                                                      blur=1.0), atol=1e-5)  # float32 height
    assert run("generate", str(src), "-o", str(tmp_path / "n2.png"), "--height", str(tmp_path / "hf.npy"),
               "--strength", "6")[0] == 0
    assert np.allclose(np.load(tmp_path / "hf.npy"), h / 65535.0 * 6, atol=1e-5)


@pytest.mark.parametrize("extra, word", [
    (["--ao", "{t}/ao.dds"], "--ao"),  # a block-compressed AO is not written
    (["--height", "{t}/h.tga"], "--height"),  # TGA cannot hold a 16-bit height
    (["--ao", "{t}/n.png"], "the same file as"),
    (["--ao", "{t}/a.png", "--curvature", "{t}/./a.png"], "the same file as"),
    (["--ao", "{t}/missing/ao.png"], "missing/ao.png"),  # the file named
    (["--ao", "{t}/ao.png", "--ao-radius", "0"], "--ao-radius"),
    (["--curvature", "{t}/c.png", "--curvature-radius", "0"], "--curvature-radius"),
    (["--roughness", "{t}/r.png", "--roughness-base", "1.5"], "--roughness-base"),
    (["--roughness", "{t}/r.dds"], "--roughness"),
])
def test_a_bad_extra_output_is_refused_before_any_work(tmp_path, extra, word):
    src = write_image(tmp_path / "s.png", np.round(periodic_height(32, seed=1) * 255).astype(np.uint8))
    before = sorted(p.name for p in tmp_path.iterdir())
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "n.png"), *[w.format(t=tmp_path) for w in extra])
    assert code == 2 and word in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, the normal map neither


def test_a_folder_batch_refuses_an_extra_output(tmp_path):
    for k in range(2):
        write_image(tmp_path / f"s{k}.png", np.zeros((8, 8), np.uint8))
    code, _, err = run("generate", str(tmp_path / "s*.png"), "-o", str(tmp_path / "out/"), "--ao",
                       str(tmp_path / "ao.png"))
    assert code == 2 and "--ao" in err and not (tmp_path / "out").exists()


def test_the_studios_download_of_another_map_is_the_commands_file(tmp_path):
    from fastapi.testclient import TestClient

    from normalkit.web.app import create_app
    from normalkit.web.session import Session

    src = write_image(tmp_path / "rock.png", np.round(periodic_height(48, seed=7) * 255).astype(np.uint8))
    session = Session([str(src)], builtins=False)
    try:
        with TestClient(create_app(session), base_url="http://127.0.0.1:8765",
                        headers={"X-Normalkit-Token": session.token}) as client:
            for m, fmt in (("ao", "png"), ("curvature", "tif"), ("height", "png"), ("roughness", "png")):
                q = f"image=i1&map={m}&format={fmt}&strength=11&ao_radius=6&curvature_radius=4"
                r = client.get(f"/api/download?{q}")
                assert r.status_code == 200, r.text
                assert r.headers["content-disposition"] == f'attachment; filename="rock_{m}.{fmt}"'
                words = client.get(f"/api/command?{q}").json()["command"].split()[1:]
                assert words[:2] == ["generate", "rock.png"] and f"--{m}" in words
                words[1] = str(src)
                words[words.index("-o") + 1] = str(tmp_path / f"n_{m}.png")
                words[words.index(f"--{m}") + 1] = str(tmp_path / f"cli_{m}.{fmt}")
                code, _, err = run(*words)
                assert code == 0, err
                assert r.content == (tmp_path / f"cli_{m}.{fmt}").read_bytes()
                view = client.get(f"/api/surface.png?{q}")
                assert view.status_code == 200 and view.content.startswith(b"\x89PNG")
            r = client.get("/api/download?image=i1&map=height&format=tga")
            assert r.status_code == 400 and "rock_height.tga" in r.json()["error"]
            assert "/" not in r.json()["error"].split(":")[0]
            assert client.get("/api/surface.png?image=i1&map=normal").status_code == 400
    finally:
        session.close()


# ---------------------------------------------------------------- tiling (generate/seamless.py)
def test_an_image_that_does_not_tile_is_said_so_and_made_to_tile():
    from normalkit.generate.seamless import NOT_TILING, make_seamless, seam_ratio

    rng = np.random.default_rng(2)
    y, x = np.mgrid[0:96, 0:128] / 96
    photo = x + 0.05 * rng.standard_normal(x.shape)  # a ramp: its left and right edges differ by 1
    assert seam_ratio(periodic_height(128, seed=1)) < 1.5 < NOT_TILING < seam_ratio(photo)
    tiled = make_seamless(photo)
    assert seam_ratio(tiled) < 1.5
    assert tiled[48, 64] == np.float32(photo[48, 64])  # the middle is the image itself
    assert np.allclose(make_seamless(np.full((10, 14), 0.3)), 0.3)  # the weights sum to one


def test_generate_notes_a_seam_and_seamless_removes_it(tmp_path):
    rng = np.random.default_rng(4)
    y, x = np.mgrid[0:64, 0:64] / 64
    src = write_image(tmp_path / "photo.png", np.round(np.clip(x + 0.03 * rng.standard_normal(x.shape), 0, 1)
                                                         * 255).astype(np.uint8))
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "a.png"))
    assert code == 0 and "photo.png does not tile" in err and "--seamless" in err
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "b.png"), "--seamless")
    assert code == 0 and "does not tile" not in err
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "c.png"), "--edges", "clamp")
    assert code == 0 and "does not tile" not in err
    def stripe(name):  # the seam of a wrapped map: a steep x slope in its first and last columns
        red = read_image(tmp_path / name).pixels[..., 0].astype(float) - 128
        return np.abs(red[:, [0, -1]]).mean() / np.abs(red[:, 2:-2]).mean()

    assert stripe("b.png") < 2 < 5 < stripe("a.png")
    tiles = write_image(tmp_path / "tiles.png", np.round(periodic_height(64, seed=3) * 255).astype(np.uint8))
    assert "does not tile" not in run("generate", str(tiles), "-o", str(tmp_path / "d.png"))[2]


def test_the_studio_says_the_commands_tiling_note(tmp_path):
    from fastapi.testclient import TestClient

    from normalkit.web.app import create_app
    from normalkit.web.session import Session

    y, x = np.mgrid[0:64, 0:64] / 64
    src = write_image(tmp_path / "ramp.png", np.round(x * 255).astype(np.uint8))
    session = Session([str(src)], builtins=False)
    try:
        with TestClient(create_app(session), base_url="http://127.0.0.1:8765",
                        headers={"X-Normalkit-Token": session.token}) as client:
            assert client.get("/api/state").json()["images"][0]["tiles"] is False
            note = client.get("/api/map.rgba?image=i1").headers.get("x-normalkit-note", "")
            assert note.startswith("the image does not tile") and "--seamless" in note
            for q in ("seamless=1", "edges=clamp"):
                assert "x-normalkit-note" not in client.get(f"/api/map.png?image=i1&{q}").headers
    finally:
        session.close()
