"""Block-compressed normal maps: the angular error each format costs, Z rebuilt from BC5, DDS files read by a
second reader nobody here wrote (NVIDIA Texture Tools' nvdecompress) and NVTT's own files read by normalkit, and
the renderer drawing a BC5 map as it draws its decoded PNG."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from normalkit.errors import NormalkitError
from normalkit.generate import normals_from_height
from normalkit.io import read_image, read_normal_map, write_image, write_normal_map

from .conftest import periodic_height
from .test_cli import run

pytest.importorskip("etcpak")
pytest.importorskip("texture2ddecoder")
from normalkit.maps.compress import compress, decode_level, texels_to_normals  # noqa: E402

NVDECOMPRESS = shutil.which("nvdecompress")
#: (mean, p99) upper bounds in degrees on a smooth generated map (measured: bc5 0.21/0.51, bc7 0.29/0.79,
#: bc1 1.45/4.44, rgba8 and rg8 0.17/0.30: the 8-bit step)
BOUNDS = {"bc5": (0.3, 0.7), "bc7": (0.5, 1.2), "bc1": (2.0, 6.0), "rgba8": (0.25, 0.4), "rg8": (0.25, 0.4)}


@pytest.fixture(scope="module")
def smooth():
    return normals_from_height(periodic_height(256, seed=1), strength=20)


@pytest.mark.parametrize("fmt", sorted(BOUNDS))
def test_round_trip_error_per_format(smooth, fmt):
    from normalkit.maps.compress import angular_error

    levels, report = compress(smooth, fmt, mips=True)
    assert [(lv.width, lv.height) for lv in levels][:3] == [(256, 256), (128, 128), (64, 64)] and len(levels) == 9
    back = texels_to_normals(decode_level(levels[0].data, 256, 256, fmt))
    mean, p99, _ = angular_error(smooth, back)  # measured here, against the float map, not taken from the report
    assert mean < BOUNDS[fmt][0] and p99 < BOUNDS[fmt][1], (fmt, mean, p99)
    assert report[0].mean_deg == pytest.approx(mean, abs=1e-3)


def test_a_baked_map_survives_bc5(tmp_path):
    from normalkit.bake import bake_normals
    from normalkit.bake.examples import bumpy_sphere_pair
    from normalkit.maps.compress import angular_error

    high, low = bumpy_sphere_pair(subdivisions=4)
    baked = bake_normals(high, low, size=128, extrusion=0.1, max_distance=0.2).normals
    levels, _ = compress(baked, "bc5")
    mean, _, _ = angular_error(baked, texels_to_normals(decode_level(levels[0].data, 128, 128, "bc5")))
    assert mean < 1.0


def test_z_rebuilt_from_bc5_is_the_unit_vectors_z(smooth):
    levels, _ = compress(smooth, "bc5")
    xy = decode_level(levels[0].data, 256, 256, "bc5").astype(np.float64) / 255 * 2 - 1
    ref = np.sqrt(np.clip(1 - xy[..., 0] ** 2 - xy[..., 1] ** 2, 0, None))
    ref_n = np.dstack([xy, ref]) / np.linalg.norm(np.dstack([xy, ref]), axis=-1, keepdims=True)
    got = texels_to_normals(decode_level(levels[0].data, 256, 256, "bc5"))
    assert np.abs(got - ref_n).max() < 1e-6


@pytest.mark.skipif(NVDECOMPRESS is None, reason="nvdecompress not installed (apt-get install libnvtt-bin)")
@pytest.mark.parametrize("fmt", ["bc5", "bc1"])
def test_nvdecompress_reads_our_dds_as_we_do(tmp_path, smooth, fmt):
    from PIL import Image

    src = write_normal_map(tmp_path / "n.png", smooth)
    dds = tmp_path / "n.dds"
    assert run("encode", str(src), "-o", str(dds), "--format", fmt, "--mips")[0] == 0
    subprocess.run([NVDECOMPRESS, str(dds)], check=True, capture_output=True, timeout=120)
    theirs = np.asarray(Image.open(tmp_path / "n.tga"))
    ours = read_image(dds).pixels
    channels = ours.shape[2]
    assert np.array_equal(theirs[..., :channels], ours)


@pytest.mark.skipif(shutil.which("nvcompress") is None, reason="nvcompress not installed (apt-get install libnvtt-bin)")
def test_we_read_nvcompress_bc5(tmp_path, smooth):
    from normalkit.maps.compress import angular_error

    src = write_normal_map(tmp_path / "n.png", smooth)
    subprocess.run(["nvcompress", "-bc5", "-normal", "-nomips", str(src), str(tmp_path / "nv.dds")], check=True,
                   capture_output=True, timeout=120)
    n, _ = read_normal_map(tmp_path / "nv.dds")
    assert n.shape == (256, 256, 3) and angular_error(smooth, n)[0] < 1.5


def test_the_renderer_draws_a_bc5_map_as_its_decoded_png(tmp_path, smooth):
    pytest.importorskip("moderngl")
    from normalkit.codec import encode

    src = write_normal_map(tmp_path / "n.png", smooth)
    dds = tmp_path / "n.dds"
    assert run("encode", str(src), "-o", str(dds), "--format", "bc5")[0] == 0
    decoded, _ = read_normal_map(dds)
    png = write_image(tmp_path / "decoded.png", encode(decoded, bits=16))
    outs = []
    for m in (dds, png):
        out = tmp_path / f"r_{m.suffix[1:]}.png"
        code, _, err = run("render", "rocks-sphere", "-o", str(out), "--normal-map", str(m), "--size", "160x120",
                           "--samples", "1")
        assert code == 0, err
        outs.append(read_image(out).pixels.astype(int))
    assert np.abs(outs[0] - outs[1]).max() <= 1


def test_encode_report_and_bad_files(tmp_path, smooth):
    src = write_normal_map(tmp_path / "n.png", smooth)
    code, text, err = run("encode", str(src), "-o", str(tmp_path / "n.dds"), "--format", "bc7", "--quality", "fast",
                          "--mips", "--json", "--report", str(tmp_path / "r.json"))
    assert code == 0, err
    rep = json.loads(text)
    assert rep == json.loads((tmp_path / "r.json").read_text()) and len(rep["levels"]) == 9
    assert {"mean_deg", "p99_deg", "max_deg", "bits_per_texel", "encode_seconds"} <= set(rep["levels"][0])
    assert rep["convention"] == "opengl"
    blob = (tmp_path / "n.dds").read_bytes()
    (tmp_path / "cut.dds").write_bytes(blob[:200])
    with pytest.raises(NormalkitError, match="truncated"):
        read_image(tmp_path / "cut.dds")
    huge = bytearray(blob)
    huge[12:20] = (1 << 20).to_bytes(4, "little") * 2  # claims 1M x 1M
    (tmp_path / "huge.dds").write_bytes(bytes(huge))
    with pytest.raises(NormalkitError, match="pixel limit"):
        read_image(tmp_path / "huge.dds")
    code, _, err = run("encode", str(src), "-o", str(tmp_path / "x.ktx"))
    assert code == 2 and ".dds" in err


def test_generate_and_convert_write_dds_with_mips(tmp_path):
    h = write_image(tmp_path / "h.png", np.round(periodic_height(64) * 255).astype(np.uint8))
    assert run("generate", str(h), "-o", str(tmp_path / "g.dds"))[0] == 0
    from normalkit.io.dds import read_dds

    fmt, levels = read_dds(tmp_path / "g.dds", max_pixels=1 << 20)
    assert fmt == "bc5" and len(levels) == 7
    png = tmp_path / "g.png"
    assert run("generate", str(h), "-o", str(png))[0] == 0
    a, _ = read_normal_map(png)
    b, _ = read_normal_map(tmp_path / "g.dds")
    from normalkit.maps.compress import angular_error

    assert angular_error(a, b)[0] < 1.5  # BC5 on a small, strongly sloped map (the smooth-map bounds: above)


@pytest.mark.parametrize("fmt, model", [("bc5", 131), ("bc7", 133), ("bc1", 128), ("rgba8", 1), ("rg8", 1)])
def test_ktx2_files_read_by_ktx_parse(tmp_path, smooth, fmt, model):
    """The KTX2 writer is hand-made from the specification (no libktx installs here): the npm reader ktx-parse
    must see the format, the sizes, every level's bytes, the DFD and the green convention we wrote."""
    import hashlib
    import os

    from .conftest import node_tool

    base = node_tool("ktx-parse")
    if base is None:
        pytest.skip("node or the npm package ktx-parse is missing (make installs it into .venv/npm)")
    from normalkit.io.ktx2 import VK_FORMAT, read_ktx2

    src = write_normal_map(tmp_path / "n.png", smooth)
    out = tmp_path / "n.ktx2"
    assert run("encode", str(src), "-o", str(out), "--format", fmt, "--mips", "--y", "directx")[0] == 0
    tool = Path(__file__).parent / "tools" / "read_ktx2.js"
    seen = json.loads(subprocess.run(["node", str(tool), str(out)], capture_output=True, text=True,
                                     check=True, timeout=60, env={**os.environ, "NODE_PATH": str(base)}).stdout)
    _, levels, pairs = read_ktx2(out, max_pixels=1 << 20)
    assert seen["vkFormat"] == VK_FORMAT[fmt] and (seen["pixelWidth"], seen["pixelHeight"]) == (256, 256)
    assert [lv["sha256"] for lv in seen["levels"]] == [hashlib.sha256(lv.data).hexdigest() for lv in levels]
    assert len(levels) == 9 and seen["keyValue"]["normalkit:convention"] == "directx" == pairs["normalkit:convention"]
    assert seen["keyValue"]["KTXorientation"] == "rd"
    assert seen["colorModel"] == model and seen["transferFunction"] == 1
    assert len(seen["samples"]) == {"bc5": 2, "rgba8": 4, "rg8": 2}.get(fmt, 1)
    n, declared = read_normal_map(out)  # the tag is read back: the map comes out Y+ again
    from normalkit.maps.compress import angular_error

    assert declared is not None and declared.value == "directx" and angular_error(smooth, n)[0] < BOUNDS[fmt][0]


def test_toksvig_variance_rides_in_alpha(tmp_path, smooth):
    from normalkit.maps import mip_chain
    from normalkit.maps.compress import compress

    levels, _ = compress(smooth, "rgba8", mips=True, toksvig=True)
    chain = mip_chain(smooth, toksvig=True)
    for lv, ref in zip(levels, chain, strict=True):
        alpha = np.frombuffer(lv.data, np.uint8).reshape(lv.height, lv.width, 4)[..., 3]
        assert np.array_equal(alpha, np.round(np.clip(ref.variance, 0, 1) * 255).astype(np.uint8))
    assert np.frombuffer(levels[-1].data, np.uint8)[3] > 0  # the 1x1 level carries the whole map's variance
    src = write_normal_map(tmp_path / "n.png", smooth)
    code, _, err = run("encode", str(src), "-o", str(tmp_path / "n.dds"), "--format", "bc5", "--toksvig")
    assert code == 2 and "alpha" in err and not (tmp_path / "n.dds").exists()


# ---------------------------------------------------------------- normalkit's BC5 encoder (maps/_bc5.py)
def _bc4_block(e0: int, e1: int, idx) -> bytes:
    bits = sum(int(v) << (3 * k) for k, v in enumerate(idx))
    return bytes([e0, e1]) + bits.to_bytes(6, "little")


def test_the_encoders_palette_is_texture2ddecoders():
    """The palette the encoder optimises (and measures its error with) is the one texture2ddecoder decodes:
    every entry of 2,000 random endpoint pairs, both modes."""
    import texture2ddecoder

    from .twins.bc5 import _palette  # the compiled encoder's twin: its blocks are the same bytes (test_native)

    rng = np.random.default_rng(3)
    pal = np.empty(8, np.int64)
    pairs = [tuple(p) for p in rng.integers(0, 256, (2000, 2))] + [(255, 0), (0, 255), (7, 7), (200, 199)]
    for e0, e1 in pairs:
        idx = np.arange(16) % 8
        data = _bc4_block(int(e0), int(e1), idx) * 2
        got = np.frombuffer(texture2ddecoder.decode_bc5(data, 4, 4), np.uint8).reshape(16, 4)[:, 2]
        _palette(int(e0), int(e1), pal)
        if e0 > e1 or e0 == e1:  # the 6-value mode is used only for a constant block (e0 == e1)
            assert list(got) == [pal[i] for i in idx], (e0, e1)


@pytest.mark.parametrize("directx", [False, True])
def test_the_error_measured_in_the_encoders_pass_is_the_decoders(directx):
    """Each texel's angle as the encoder measures it equals the angle after texture2ddecoder decodes the blocks
    (an odd size: partial blocks at the right and bottom edges)."""
    from normalkit.codec import flip_stored_green
    from normalkit.maps._bc5 import encode_bc5
    from normalkit.maps.compress import angular_error, degrees_summary

    n = normals_from_height(periodic_height(128, seed=4)[:75, :93] * 3, strength=40)
    data, angles = encode_bc5(n, "normal", directx=directx, measure=True)
    texels = decode_level(data, 93, 75, "bc5")
    decoded = texels_to_normals(flip_stored_green(texels) if directx else texels)
    assert np.allclose(degrees_summary(angles), angular_error(n, decoded), atol=1e-5)
    report = compress(n, "bc5", y="directx" if directx else "opengl")[1][0]
    assert abs(report.mean_deg - angular_error(n, decoded)[0]) < 1e-3


def _exhaustive_bc4(values: np.ndarray) -> np.ndarray:
    """The best BC4 decoding of one 16-value block by squared error, over every pair e0 > e1 within two steps
    of the values' range (brute force in NumPy, the palette as texture2ddecoder decodes it)."""
    lo, hi = max(0, int(np.floor(values.min())) - 2), min(255, int(np.ceil(values.max())) + 2)
    e0, e1 = np.meshgrid(np.arange(lo, hi + 1), np.arange(lo, hi + 1), indexing="ij")
    keep = e0 > e1
    e0, e1 = e0[keep], e1[keep]
    if e0.size == 0:
        return np.full(16, float(np.clip(np.round(values.mean()), 0, 255)))
    i = np.arange(1, 7)
    pal = np.concatenate([e0[:, None], e1[:, None], ((7 - i) * e0[:, None] + i * e1[:, None]) // 7], axis=1)
    err = (pal[:, None, :] - values[None, :, None]) ** 2  # (pairs, texels, 8)
    best = err.min(axis=2).sum(axis=1).argmin()
    return pal[best][err[best].argmin(axis=1)].astype(float)


def test_bc5_is_as_good_as_an_exhaustive_endpoint_search_per_channel():
    """On a noisy map (every block spans many steps), the default quality's mean angle is at most that of the
    exhaustive per-channel search (it takes the two channels together for the angle), its p99 within 5 %."""
    from normalkit.maps._bc5 import encode_bc5
    from normalkit.maps.compress import angular_error

    rng = np.random.default_rng(9)
    n = normals_from_height(np.clip(periodic_height(64, seed=2) + 0.08 * rng.standard_normal((64, 64)), 0, 1),
                            strength=4)
    data, _ = encode_bc5(n, "normal")
    ours = angular_error(n, texels_to_normals(decode_level(data, 64, 64, "bc5")))
    targets = (n[..., :2].astype(np.float64) + 1) * 127.5
    best = np.empty((64, 64, 2))
    for by in range(16):
        for bx in range(16):
            for c in range(2):
                block = targets[4 * by:4 * by + 4, 4 * bx:4 * bx + 4, c].ravel()
                best[4 * by:4 * by + 4, 4 * bx:4 * bx + 4, c] = _exhaustive_bc4(block).reshape(4, 4)
    oracle = angular_error(n, texels_to_normals(best.astype(np.uint8)))
    assert ours[0] <= oracle[0] * 1.001 and ours[1] <= oracle[1] * 1.05, (ours, oracle)


@pytest.mark.parametrize("kind", ["smooth", "noisy", "hard", "flat"])
def test_bc5_beats_etcpaks_on_every_kind_of_map(kind):
    """etcpak's BC5 (the encoder before this one, a peer) on the same maps: a lower mean and p99 on each kind."""
    import etcpak

    from normalkit.maps._bc5 import encode_bc5
    from normalkit.maps.compress import _rgba8, angular_error

    rng = np.random.default_rng(5)
    y, x = np.mgrid[0:128, 0:128] / 128
    h = {"smooth": periodic_height(128, seed=6),
         "noisy": np.clip(periodic_height(128, seed=6) + 0.08 * rng.standard_normal((128, 128)), 0, 1),
         "hard": np.clip(np.minimum(np.minimum(x * 8 % 1, 1 - x * 8 % 1), np.minimum(y * 8 % 1, 1 - y * 8 % 1)) / 0.1,
                         0, 1),
         "flat": np.sqrt(np.clip(0.01 - (x - 0.5) ** 2 - (y - 0.5) ** 2, 0, None)) * 5}[kind]
    n = normals_from_height(h, strength=8)
    ours = angular_error(n, texels_to_normals(decode_level(encode_bc5(n)[0], 128, 128, "bc5")))
    peer = etcpak.compress_bc5(np.ascontiguousarray(_rgba8(n)).tobytes(), 128, 128)
    theirs = angular_error(n, texels_to_normals(decode_level(peer, 128, 128, "bc5")))
    assert ours[0] < theirs[0] and ours[1] <= theirs[1] * 1.02, (ours, theirs)


def test_kth_smallest_is_numpys_partition_on_every_kind_of_array():
    """The p99 of every report comes from kth_smallest's radix select: the value np.partition gives, for arrays
    with duplicates (a flat map's angles, where np.partition is slow), negatives, signed zeros, infinities and
    NaNs, at every k."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from normalkit.maps.compress import kth_smallest

    size = 70_000  # above the size where the radix select takes over
    specials = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 1e-45, -1e-45, 3.4e38, 1.0, 1.0], np.float32)

    @settings(max_examples=60, deadline=None)
    @given(st.integers(0, 2**31 - 1), st.sampled_from(["normal", "few", "specials", "flat"]), st.floats(0, 1))
    def check(seed, kind, q):
        rng = np.random.default_rng(seed)
        if kind == "normal":
            v = rng.standard_normal(size).astype(np.float32)
        elif kind == "few":
            v = rng.choice(np.float32([0.5, 0.25, -2.0]), size)
        elif kind == "specials":
            v = rng.choice(specials, size)
        else:  # mostly one value, as a flat map's angles
            v = np.where(rng.random(size) < 0.995, np.float32(0.0123), rng.random(size).astype(np.float32))
        k = int(q * (size - 1))
        want, got = np.partition(v, k)[k], kth_smallest(v, k)
        assert (np.isnan(want) and np.isnan(got)) or want == got, (kind, k, want, got)

    check()
