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
#: (mean, p99) upper bounds in degrees on a smooth generated map (measured: bc5 0.57/1.19, bc7 0.29/0.79,
#: bc1 1.45/4.44, rgba8 and rg8 0.17/0.30: the 8-bit step)
BOUNDS = {"bc5": (0.8, 1.6), "bc7": (0.5, 1.2), "bc1": (2.0, 6.0), "rgba8": (0.25, 0.4), "rg8": (0.25, 0.4)}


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
