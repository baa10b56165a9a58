import subprocess

import numpy as np
import pytest

from normalkit.codec import renormalize
from normalkit.errors import NormalkitError
from normalkit.generate import normals_from_height
from normalkit.io import read_normal_map, write_image
from normalkit.maps import blend, check_map, detect_convention, flip_green, height_from_normals, mip_chain

from .conftest import angle_deg, periodic_height


def random_map(size=32, seed=0, tilt=0.5):
    v = np.random.default_rng(seed).normal(size=(size, size, 3)).astype(np.float32) * tilt
    v[..., 2] = 1.0
    return renormalize(v)


def test_flip_green_twice_is_identity():
    n = random_map()
    assert np.array_equal(flip_green(flip_green(n)), n)
    assert np.array_equal(flip_green(n)[..., 1], -n[..., 1])


@pytest.mark.parametrize("method", ["rnm", "udn", "whiteout"])
def test_blending_a_flat_detail_returns_the_base(method):
    base = random_map()
    flat = np.zeros_like(base)
    flat[..., 2] = 1
    assert angle_deg(blend(base, flat, method=method), base).max() < 1e-3


def test_rnm_on_a_flat_base_returns_the_detail_and_rotates_it_on_a_tilted_one():
    detail = random_map(seed=1)
    flat = np.zeros_like(detail)
    flat[..., 2] = 1
    assert angle_deg(blend(flat, detail, method="rnm"), detail).max() < 1e-3
    # base tilted by 30 deg about Y: the blended result is the detail rotated by the same rotation
    a = np.radians(30)
    base = np.broadcast_to(np.float32([np.sin(a), 0, np.cos(a)]), detail.shape).copy()
    rot = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]], np.float32)
    got = blend(base, detail, method="rnm")
    # RNM rotates the detail by the shortest-arc rotation from +Z to the base: about Y here
    assert angle_deg(got, detail @ rot.T).max() < 1e-3


def test_blend_shapes_and_method_are_checked():
    with pytest.raises(NormalkitError, match="method"):
        blend(random_map(), random_map(), method="overlay")
    with pytest.raises(NormalkitError, match="detail"):
        blend(random_map(32), random_map(16))


def test_height_normals_height_round_trip_wrap():
    h = periodic_height(64, seed=3) * 8.0  # in texel units of strength 1
    n = normals_from_height(h, strength=1.0, kernel="central", edges="wrap")
    res = height_from_normals(n, edges="wrap")
    assert np.abs((res.height - res.height.mean()) - (h - h.mean())).max() < 1e-3 * 8
    assert res.error_deg < 0.01


def test_height_from_non_tileable_map_with_mirror():
    y, x = np.mgrid[0:48, 0:64].astype(np.float32)
    h = 0.05 * x + 3 * np.exp(-((x - 40) ** 2 + (y - 20) ** 2) / 60)  # ramp + bump: not periodic
    n = normals_from_height(h, strength=1.0, kernel="central", edges="clamp")
    mirror = height_from_normals(n, edges="mirror")
    wrap = height_from_normals(n, edges="wrap")
    assert mirror.error_deg < 0.5 * wrap.error_deg
    assert mirror.error_deg < 0.5


def test_mip_chain_sizes_unit_length_and_toksvig():
    levels = mip_chain(random_map(16, tilt=1.0), toksvig=True)
    assert [lv.normals.shape[:2] for lv in levels] == [(16, 16), (8, 8), (4, 4), (2, 2), (1, 1)]
    for lv in levels:
        assert np.allclose(np.linalg.norm(lv.normals, axis=-1), 1, atol=1e-5)
    assert levels[0].variance.max() == 0 and levels[1].variance.mean() > 0.05
    flat = np.zeros((8, 8, 3), np.float32)
    flat[..., 2] = 1
    assert all(lv.variance.max() < 1e-6 for lv in mip_chain(flat, toksvig=True))
    # averaging two opposite 45-degree tilts gives straight up with |avg| = cos 45
    pair = np.zeros((1, 2, 3), np.float32)
    pair[0, 0], pair[0, 1] = (0.7071, 0, 0.7071), (-0.7071, 0, 0.7071)
    top = mip_chain(pair, toksvig=True)[1]
    assert np.allclose(top.normals[0, 0], (0, 0, 1), atol=1e-4)
    assert np.isclose(top.variance[0, 0], (1 - 0.7071) / 0.7071, atol=1e-3)


def test_convention_detection_from_curl():
    h = periodic_height(96, seed=5)
    gl = normals_from_height(h, strength=30, kernel="sobel")
    conv, conf = detect_convention(gl)
    assert conv == "opengl" and conf > 0.8
    conv, conf = detect_convention(flip_green(gl))
    assert conv == "directx" and conf > 0.8
    flat = np.zeros((16, 16, 3), np.float32)
    flat[..., 2] = 1
    assert detect_convention(flat)[0] == "unknown"
    # inverting the height flips both slopes: still curl-free, still "opengl"
    assert detect_convention(normals_from_height(1 - h, strength=30))[0] == "opengl"


def test_check_map_report():
    n = normals_from_height(periodic_height(64), strength=20)
    r = check_map(n)
    assert r.valid and r.seamless and r.z_nonpositive_fraction == 0
    assert abs(r.unit_length["mean"] - 1) < 1e-5
    bad = n.copy()
    bad[:4, :, 2] = -0.5
    assert not check_map(bad).valid and check_map(bad).z_nonpositive_fraction > 0
    ramp = normals_from_height(np.tile(np.linspace(0, 1, 64, dtype=np.float32), (64, 1)), strength=10,
                               edges="clamp")
    assert not check_map(ramp).seamless


def test_gegl_maps_are_detected_as_directx(gegl, tmp_path):
    """GEGL's normal-map filter writes Y- maps: a peer's output, read with our detector."""
    h = periodic_height(128, seed=7)
    src = tmp_path / "h.png"
    write_image(src, np.round(h * 255).astype(np.uint8))
    out = tmp_path / "gegl.png"
    subprocess.run([gegl, str(src), "--", "gegl:normal-map", "scale=4", "tileable=true", "gegl:png-save",
                    f"path={out}", "bitdepth=8"], check=True, capture_output=True, timeout=120)
    raw, _ = read_normal_map(out, y="opengl", normalize=False)
    conv, conf = detect_convention(raw)
    assert conv == "directx" and conf > 0.5
    # and its x tilt agrees with ours: both point away from the uphill direction
    ours = normals_from_height(h, strength=4, kernel="central")
    corr = np.corrcoef(raw[..., 0].ravel(), ours[..., 0].ravel())[0, 1]
    assert corr > 0.9


def test_toksvig_variance_comes_from_the_full_resolution_footprint():
    """Every level's variance is that of the level-0 unit vectors under its texel, coarse levels included
    (a chain that renormalised each level before averaging under-reported: the 1x1 level gave 0)."""
    n = random_map(64, tilt=0.8)
    unit = n / np.linalg.norm(n.astype(np.float64), axis=-1, keepdims=True)
    for k, lv in enumerate(mip_chain(n, toksvig=True)):
        f = 2**k
        block = unit.reshape(64 // f, f, 64 // f, f, 3).mean(axis=(1, 3))  # the footprint's mean, in float64
        length = np.linalg.norm(block, axis=-1)
        assert np.allclose(lv.variance, (1 - length) / length, rtol=1e-4, atol=1e-6), k
        assert np.allclose(lv.normals, block / length[..., None], atol=1e-5)
    assert mip_chain(n, toksvig=True)[-1].variance[0, 0] > 0.05
