import numpy as np
import pytest

from normalkit.errors import NormalkitError
from normalkit.generate import KERNELS, height_from_image, normals_from_height
from normalkit.maps import seam_ratio

from .conftest import angle_deg, periodic_height


def expected(nx, ny):
    v = np.array([nx, ny, 1.0])
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("kernel", sorted(KERNELS))
@pytest.mark.parametrize("edges", ["wrap", "clamp"])
def test_ramp_gives_exact_normal_for_every_kernel(kernel, edges):
    s, k = 0.004, 5.0
    x = np.arange(48, dtype=np.float32)
    ramp_x = np.tile(s * x, (40, 1))  # rises to the right
    ramp_down = np.tile((s * x[:40])[:, None], (1, 48))  # rises toward the image bottom
    nx = normals_from_height(ramp_x, strength=k, kernel=kernel, edges=edges)
    ny = normals_from_height(ramp_down, strength=k, kernel=kernel, edges=edges)
    cut = slice(None) if edges == "clamp" else slice(3, -3)  # wrap has the ramp's jump at the seam
    # a height rising to the right tilts the normal left; rising downward tilts it up the image (+Y)
    assert np.abs(nx[:, cut] - expected(-k * s, 0)).max() < 1e-5
    assert np.abs(ny[cut, :] - expected(0, k * s)).max() < 1e-5


def test_unit_length_and_dtype():
    n = normals_from_height(np.random.default_rng(0).random((50, 70)).astype(np.float32), strength=8)
    assert n.dtype == np.float32 and n.shape == (50, 70, 3)
    assert np.allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    assert (n[..., 2] > 0).all()


def test_integer_heights_read_as_fraction_of_full_scale():
    h8 = (np.random.default_rng(0).random((32, 32)) * 255).astype(np.uint8)
    h16 = h8.astype(np.uint16) * 257
    a = normals_from_height(h8, strength=3)
    assert np.allclose(a, normals_from_height(h8.astype(np.float32) / 255, strength=3), atol=1e-6)
    assert np.allclose(a, normals_from_height(h16, strength=3), atol=1e-6)


def test_flat_height_is_straight_up():
    n = normals_from_height(np.full((16, 16), 0.5, np.float32), strength=10)
    assert np.array_equal(n, np.broadcast_to(np.float32([0, 0, 1]), n.shape))


def test_tileable_input_gives_seamless_map_only_with_wrap():
    h = periodic_height(64)
    wrap = normals_from_height(h, strength=20, edges="wrap")
    clamp = normals_from_height(h, strength=20, edges="clamp")
    assert seam_ratio(wrap) < 1.5
    # the seamless map equals the same map computed on a shifted tile, shifted back
    shifted = normals_from_height(np.roll(h, (17, 5), axis=(0, 1)), strength=20, edges="wrap")
    assert np.allclose(np.roll(shifted, (-17, -5), axis=(0, 1)), wrap, atol=1e-6)
    assert not np.allclose(clamp[:, 0], wrap[:, 0], atol=1e-3)


def test_directx_flips_only_green():
    h = periodic_height(32)
    gl = normals_from_height(h, strength=10)
    dx = normals_from_height(h, strength=10, y="directx")
    assert np.allclose(dx[..., 1], -gl[..., 1]) and np.allclose(dx[..., [0, 2]], gl[..., [0, 2]])


def test_min_z_limits_the_slope():
    h = periodic_height(32)
    n = normals_from_height(h, strength=200, min_z=0.7)
    assert n[..., 2].min() >= 0.7 - 1e-5
    free = normals_from_height(h, strength=200)
    gentle = free[..., 2] > 0.7
    assert np.allclose(n[gentle], free[gentle], atol=1e-5)  # only steep texels change
    tilted = np.linalg.norm(free[..., :2], axis=-1) > 1e-3  # the direction of tilt is kept
    a = n[..., :2][tilted] / np.linalg.norm(n[..., :2][tilted], axis=-1, keepdims=True)
    b = free[..., :2][tilted] / np.linalg.norm(free[..., :2][tilted], axis=-1, keepdims=True)
    assert np.allclose(a, b, atol=1e-4)


@pytest.mark.parametrize("scales", ["fine", "medium", "coarse", (0.0, 1.0, 1.0)])
def test_multiscale_detail_keeps_ramp_slope(scales):
    s, k = 0.003, 4.0
    ramp = np.tile((s * np.arange(64, dtype=np.float32))[None, :], (64, 1))
    n = normals_from_height(ramp, strength=k, edges="clamp", scales=scales)
    inner = slice(20, -20)  # beyond the reach of the widest band's blur (sigma 4) at the clamped edges
    assert np.abs(n[inner, inner] - expected(-k * s, 0)).max() < 1e-4


def test_coarse_detail_is_smoother_than_fine():
    h = np.random.default_rng(4).random((64, 64)).astype(np.float32)
    fine = normals_from_height(h, strength=5, scales="none")
    coarse = normals_from_height(h, strength=5, scales="coarse")
    assert coarse[..., :2].std() < 0.5 * fine[..., :2].std()


def test_height_sources():
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 0], rgba[..., 1], rgba[..., 2], rgba[..., 3] = 255, 0, 51, 102
    assert np.allclose(height_from_image(rgba, source="r"), 1.0)
    assert np.allclose(height_from_image(rgba, source="b"), 0.2)
    assert np.allclose(height_from_image(rgba, source="alpha"), 0.4)
    assert np.allclose(height_from_image(rgba, source="max"), 1.0)
    assert np.allclose(height_from_image(rgba, source="min"), 0.0)
    assert np.allclose(height_from_image(rgba, source="average"), (1 + 0.2) / 3)
    assert np.allclose(height_from_image(rgba, source="luminance"), 0.2126 + 0.0722 * 0.2, atol=1e-6)
    assert np.allclose(height_from_image(rgba, source="r", invert=True), 0.0)
    with pytest.raises(NormalkitError, match="alpha"):
        height_from_image(rgba[..., :3], source="alpha")


def test_blur_smooths_and_keeps_mean():
    h = np.random.default_rng(2).random((32, 32)).astype(np.float32)
    b = height_from_image(h, blur=2.0)
    assert b.std() < 0.3 * h.std() and abs(b.mean() - h.mean()) < 1e-4


def test_dequantize_removes_terraces_of_8_bit_ramps():
    true = np.tile(np.linspace(0.2, 0.3, 128, dtype=np.float32), (32, 1))
    q = np.round(true * 255).astype(np.uint8)
    k = 60.0
    want = normals_from_height(true, strength=k, edges="clamp")
    raw = normals_from_height(height_from_image(q, edges="clamp"), strength=k, edges="clamp")
    deq = normals_from_height(height_from_image(q, dequantize=True, edges="clamp"), strength=k, edges="clamp")
    inner = (slice(4, -4), slice(8, -8))
    # terraces: flat treads (0 deg) and steep risers, against a true tilt of 2.7 deg everywhere
    assert angle_deg(raw, want)[inner].max() > 2
    assert angle_deg(deq, want)[inner].mean() < 0.25 * angle_deg(raw, want)[inner].mean()


def test_bad_parameters_are_named():
    h = np.zeros((8, 8), np.float32)
    with pytest.raises(NormalkitError, match="kernel"):
        normals_from_height(h, kernel="laplace")
    with pytest.raises(NormalkitError, match="edges"):
        normals_from_height(h, edges="mirror")
    with pytest.raises(NormalkitError, match="height"):
        normals_from_height(np.zeros((8, 8, 3), np.float32))
    with pytest.raises(NormalkitError, match="min_z"):
        normals_from_height(h, min_z=1.5)
    with pytest.raises(NormalkitError, match="NaN"):
        normals_from_height(np.full((8, 8), np.nan, np.float32))
    with pytest.raises(NormalkitError, match="scales"):
        normals_from_height(h, scales=(-1.0, 2.0))


@pytest.mark.parametrize("bits", [8, 16])
def test_integer_output_equals_encoding_the_float_output(bits):
    from normalkit.codec import encode

    h = periodic_height(48, seed=9)
    for kw in ({}, {"min_z": 0.8}, {"y": "directx"}, {"scales": "medium"}):
        f = normals_from_height(h, strength=25, **kw)
        q = normals_from_height(h, strength=25, bits=bits, **kw)
        assert q.dtype == (np.uint8 if bits == 8 else np.uint16)
        assert np.abs(q.astype(int) - encode(f, bits=bits).astype(int)).max() <= 1  # fastmath: last ulp
    flat = normals_from_height(np.zeros((8, 8), np.float32), bits=8)
    assert (flat == (128, 128, 255)).all()
    d = normals_from_height(h, strength=25, bits=8, dither=True, seed=4)
    want = encode(normals_from_height(h, strength=25), dither=True, seed=4)  # same noise, same texels
    assert np.abs(d.astype(int) - want.astype(int)).max() <= 1
    assert not np.array_equal(d, q if bits == 8 else encode(f))  # and the dither did change some


def test_out_takes_an_rgba_buffer_and_keeps_its_alpha():
    h = periodic_height(32)
    for kw in ({}, {"scales": "fine"}):
        want = normals_from_height(h, strength=8, bits=8, **kw)
        buf = np.full((32, 32, 4), 255, np.uint8)
        got = normals_from_height(h, strength=8, bits=8, out=buf, **kw)
        assert got is buf and np.array_equal(buf[..., :3], want) and (buf[..., 3] == 255).all()
    with pytest.raises(NormalkitError, match="out"):
        normals_from_height(h, bits=8, out=np.zeros((32, 32, 4), np.uint16))
