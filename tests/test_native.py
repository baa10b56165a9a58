"""The compiled kernels (native/kernels.cpp) against their twins (tests/twins/: the numba kernels they replace,
whose arithmetic and order they must reproduce): the same bytes on every input, by exhaustive sweeps of the
options and by hypothesis over shapes and values; and bad arrays refused before any loop."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from normalkit import _native
from normalkit.generate.normals import KERNELS

from .twins.height_kernels import gradient_kernel, normals_kernel
from .twins.quantize import encode_kernel, renormalize_kernel

DTYPES = (np.uint8, np.uint16, np.float32, np.float64)


def _height(rng, dtype, shape):
    if np.issubdtype(dtype, np.integer):
        return rng.integers(0, np.iinfo(dtype).max + 1, shape).astype(dtype), 1 / np.iinfo(dtype).max
    return rng.random(shape).astype(dtype), 1.0


def _both_normals(h, scale, wrap, kernel, strength, flip, min_z, bits, seed, blocks=16, channels=3):
    d, s = KERNELS[kernel]
    odt = {None: np.float32, 8: np.uint8, 16: np.uint16}[bits]
    maxv = 0.0 if bits is None else float(2**bits - 1)
    a = np.zeros(h.shape + (channels,), odt)
    b = np.zeros(h.shape + (channels,), odt)
    normals_kernel(h, np.float32(scale), wrap, d, s, float(strength), flip, float(min_z), maxv, seed, blocks, a)
    _native.normals(h, np.float32(scale), wrap, d, s, float(strength), flip, float(min_z), maxv, seed, blocks, b)
    return a, b


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda t: np.dtype(t).name)
@pytest.mark.parametrize("kernel", list(KERNELS))
def test_normals_from_height_are_the_twins_bytes_for_every_option(dtype, kernel):
    rng = np.random.default_rng(1)
    for wrap, bits, min_z, dither, flip, shape, channels in itertools.product(
            (True, False), (None, 8, 16), (0.0, 0.3), (False, True), (1, -1), ((37, 53), (5, 9)), (3, 4)):
        if dither and bits is None:
            continue
        h, scale = _height(rng, dtype, shape)
        a, b = _both_normals(h, scale, wrap, kernel, 9.0, flip, min_z, bits, 7 if dither else -1,
                             channels=channels)
        assert a.tobytes() == b.tobytes(), (wrap, bits, min_z, dither, flip, shape, channels)


@pytest.mark.parametrize("wrap", [True, False])
def test_multi_scale_gradients_are_the_twins_bytes(wrap):
    rng = np.random.default_rng(2)
    h = rng.random((40, 31)).astype(np.float32)
    for kernel in KERNELS:
        d, s = KERNELS[kernel]
        a = np.full((40, 31, 2), 0.25, np.float32)
        b = a.copy()
        gradient_kernel(h, np.float32(1.0), wrap, d, s, np.float32(0.3), 16, a)
        _native.gradient(h, np.float32(1.0), wrap, d, s, np.float32(0.3), 16, b)
        assert a.tobytes() == b.tobytes(), kernel


@settings(max_examples=60, deadline=None)
@given(h=arrays(np.float32, st.tuples(st.integers(5, 40), st.integers(5, 40)),
                elements=st.floats(-4, 4, width=32)),
       strength=st.floats(-64, 64), min_z=st.sampled_from([0.0, 0.05, 0.5, 0.99]), wrap=st.booleans(),
       bits=st.sampled_from([None, 8, 16]), blocks=st.integers(1, 64))
def test_normals_match_the_twin_on_any_height(h, strength, min_z, wrap, bits, blocks):
    a, b = _both_normals(h, 1.0, wrap, "sobel5", strength, -1, min_z, bits, -1, blocks=blocks)
    assert a.tobytes() == b.tobytes()


@settings(max_examples=60, deadline=None)
@given(n=arrays(np.float32, st.tuples(st.integers(1, 12), st.integers(1, 12), st.sampled_from([1, 2, 3, 4])),
                elements=st.floats(-2, 2, width=32)),
       bits=st.sampled_from([8, 16]), seed=st.sampled_from([-1, 0, 5, 2**40]), flip=st.booleans())
def test_quantisation_matches_the_twin_on_any_vectors(n, bits, seed, flip):
    fl = 1 if flip and n.shape[2] > 1 else -1
    odt = np.uint8 if bits == 8 else np.uint16
    a, b = np.empty(n.shape, odt), np.empty(n.shape, odt)
    encode_kernel(n, float(2**bits - 1), seed, fl, a)
    _native.encode(n, float(2**bits - 1), seed, fl, b)
    assert a.tobytes() == b.tobytes()


def test_renormalisation_matches_the_twin_with_zeros_huge_and_nan():
    rng = np.random.default_rng(3)
    n = (rng.normal(size=(33, 21, 3)) * 0.7).astype(np.float32)
    n[0, 0], n[0, 1], n[0, 2], n[0, 3] = 0, 3e38, np.nan, 1e-30
    a, b = np.empty_like(n), np.empty_like(n)
    renormalize_kernel(n, a)
    _native.renormalize(n, b)
    assert a.tobytes() == b.tobytes()


def test_arrays_of_the_wrong_shape_or_type_are_refused_before_any_loop():
    d, s = KERNELS["sobel"]
    h = np.zeros((8, 8), np.uint8)
    with pytest.raises(ValueError, match="out"):
        _native.normals(h, np.float32(1), True, d, s, 1.0, -1, 0.0, 255.0, -1, 4, np.zeros((8, 7, 3), np.uint8))
    with pytest.raises(ValueError, match="height"):
        _native.normals(np.zeros((2, 2), np.uint8), np.float32(1), True, d, s, 1.0, -1, 0.0, 255.0, -1, 4,
                        np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(ValueError, match="encode"):
        _native.encode(np.zeros((2, 2, 3), np.float32), 255.0, -1, 5, np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(ValueError, match="height: expected uint8"):
        _native.normals(np.zeros((8, 8), np.int64), np.float32(1), True, d, s, 1.0, -1, 0.0, 255.0, -1, 4,
                        np.zeros((8, 8, 3), np.uint8))


def _bc5_maps(rng):
    for h, w in ((16, 16), (13, 22), (64, 48), (5, 3)):
        v = rng.normal(size=(h, w, 3)).astype(np.float32)
        v[..., 2] = np.abs(v[..., 2]) + 0.5
        yield v / np.linalg.norm(v, axis=-1, keepdims=True)  # noisy: every search path, the joint pass
        s = np.stack(np.meshgrid(np.linspace(-0.5, 0.5, w), np.linspace(-0.3, 0.6, h)), -1)
        f = np.dstack([s, np.ones((h, w))]).astype(np.float32)
        yield f / np.linalg.norm(f, axis=-1, keepdims=True)  # smooth
        yield np.dstack([np.zeros((h, w)), np.zeros((h, w)), np.ones((h, w))]).astype(np.float32)  # constant


@pytest.mark.parametrize("quality", [0, 1, 2])
def test_bc5_blocks_and_their_angles_are_the_twins_bytes(quality):
    from .twins.bc5 import bc5_kernel

    for n in _bc5_maps(np.random.default_rng(4)):
        for flip, measure in itertools.product((False, True), (False, True)):
            blocks = ((n.shape[0] + 3) // 4) * ((n.shape[1] + 3) // 4) * 16
            a, b = np.empty(blocks, np.uint8), np.empty(blocks, np.uint8)
            aa = np.empty(n.shape[:2] if measure else (0, 0), np.float32)
            ab = aa.copy()
            bc5_kernel(n, flip, quality, a, aa)
            _native.encode_bc5(np.ascontiguousarray(n), flip, quality, b, ab)
            assert a.tobytes() == b.tobytes() and aa.tobytes() == ab.tobytes(), (n.shape, flip, measure)


def test_the_radix_select_histogram_is_the_twins():
    from .twins.select import bits_histogram

    v = np.random.default_rng(5).normal(size=200_000).astype(np.float32)
    v[:10] = [0, -0.0, np.inf, -np.inf, np.nan, 1e-40, -1e-40, 3e38, -3e38, 1]
    bits = v.view(np.uint32)
    for high in (-1, 32768, 49000, 16000):
        a, b = np.zeros(1 << 16, np.int64), np.zeros(1 << 16, np.int64)
        bits_histogram(bits, high, a)
        _native.bits_histogram(bits, high, b)
        assert np.array_equal(a, b), high


@pytest.mark.parametrize("dtype", [np.uint8, np.float32], ids=["uint8", "float32"])
def test_the_frame_as_written_is_the_numpy_twins_bytes(dtype):
    from normalkit.render.draw import over_background

    from .twins.draw import over_background as twin

    rng = np.random.default_rng(6)
    if dtype == np.uint8:
        a = rng.integers(0, 256, (67, 45, 4)).astype(np.uint8)
        a[..., :3] = np.minimum(a[..., :3], a[..., 3:])  # premultiplied
        a[0, :8, 3], a[1, :8, 3] = 0, 255
    else:
        a = rng.random((67, 45, 4)).astype(np.float32)
        a[..., :3] *= a[..., 3:]
        a[0, :4, 3], a[2, :3, :] = 0, 7.0  # linear radiance above 1
    for background in (None, (0.2, 0.5, 1.0), (0.0, 0.0, 0.0)):
        assert over_background(a, background).tobytes() == twin(a, background).tobytes(), background


def test_welding_lengyel_and_ambient_occlusion_are_the_twins_bytes():
    from normalkit.mesh import uv_sphere

    from .twins.lengyel import _lengyel_kernel
    from .twins.surface import ao_kernel
    from .twins.weld import _weld_kernel

    rng = np.random.default_rng(7)
    rows = np.round(rng.normal(size=(5000, 8)) * 2).astype(np.float32) + np.float32(0.0)
    rows[1::7] = rows[: len(rows[1::7])]  # repeats
    a_ids, a_first, b_ids, b_first = (np.empty(len(rows), np.int64) for _ in range(4))
    count = _weld_kernel(rows, a_ids, a_first)
    assert _native.weld(rows, b_ids, b_first) == count < len(rows)
    assert np.array_equal(a_ids, b_ids) and np.array_equal(a_first[:count], b_first[:count])
    sphere = uv_sphere(24, 48)
    for mesh in (sphere, sphere.with_(positions=sphere.positions + rng.normal(size=sphere.positions.shape)
                                      .astype(np.float32) * 0.01)):
        args = (np.ascontiguousarray(mesh.positions, np.float32), np.ascontiguousarray(mesh.normals, np.float32),
                np.ascontiguousarray(mesh.uvs[0], np.float32), np.ascontiguousarray(mesh.faces, np.int64))
        a, b = np.empty((len(mesh.positions), 4), np.float32), np.empty((len(mesh.positions), 4), np.float32)
        _lengyel_kernel(*args, a)
        _native.lengyel(*args, b)
        assert a.tobytes() == b.tobytes()
    phi = (np.arange(16) + 0.5) * (2 * np.pi / 16)
    for wrap in (True, False):
        h = rng.random((40, 33)) * 3
        a, b = np.empty(h.shape), np.empty(h.shape)
        ao_kernel(h, np.cos(phi), np.sin(phi), 7, wrap, a)
        _native.ambient_occlusion(h, np.cos(phi), np.sin(phi), 7, wrap, b)
        assert a.tobytes() == b.tobytes()


def _mikk_inputs(p, n, t, row, sizes, threshold=180.0):
    import math

    from normalkit.tangents.weld import weld

    p, n, t = (np.ascontiguousarray(a, np.float32) for a in (p, n, t))
    start = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    thr = np.float32(math.cos(math.radians(np.float32(threshold))))
    wid_rows, first = weld(np.concatenate([p, n, t], axis=1))
    return (p, n, t, np.ascontiguousarray(row, np.int64), start, np.asarray(sizes, np.int64), thr,
            np.ascontiguousarray(wid_rows[row]), first)


def _mikk_cases():
    from pathlib import Path

    from normalkit.io import load_scene
    from normalkit.mesh import cube, plane, torus, uv_sphere

    for m in (uv_sphere(12, 24), cube(2.0), plane(2, 2), torus(1.0, 0.3)):
        for threshold in (180.0, 40.0):
            yield _mikk_inputs(m.positions, m.normals, m.uvs[0], m.faces.reshape(-1), np.full(len(m.faces), 3),
                               threshold)
    m = uv_sphere(10, 20)  # quads: pairs of its triangles, unindexed corners
    q = np.array([[a[0], a[1], a[2], b[2]] for a, b in zip(m.faces[::2], m.faces[1::2], strict=False)]).reshape(-1)
    for threshold in (180.0, 30.0):
        yield _mikk_inputs(m.positions[q], m.normals[q], m.uvs[0][q], np.arange(len(q)), np.full(len(q) // 4, 4),
                           threshold)
    m = uv_sphere(8, 16)  # a degenerate triangle and mirrored UVs
    p = m.positions.copy()
    p[m.faces[3, 1]] = p[m.faces[3, 0]]
    uv = m.uvs[0].copy()
    uv[:, 0] = np.where(m.positions[:, 0] > 0, 1 - uv[:, 0], uv[:, 0])
    yield _mikk_inputs(p, m.normals, uv, m.faces.reshape(-1), np.full(len(m.faces), 3))
    for name in ("NormalTangentMirrorTest.glb", "NormalTangentTest.glb"):
        for inst in load_scene(Path(__file__).parent / "assets" / "gltf" / name).instances:
            mm = inst.mesh
            yield _mikk_inputs(mm.positions, mm.normals, mm.uvs[0], mm.faces.reshape(-1), np.full(len(mm.faces), 3))


def test_mikktspace_is_the_twins_bytes_on_triangles_quads_degenerate_and_mirrored_meshes():
    from .twins.mikk import mikktspace_kernel

    for args in _mikk_cases():
        tangents, orient, degenerate = mikktspace_kernel(*args)
        ts, o = np.empty((len(args[3]), 3), np.float32), np.empty(len(args[3]), np.bool_)
        assert _native.mikktspace(*args, ts, o) == degenerate
        assert tangents.tobytes() == ts.tobytes() and np.array_equal(orient, o)
