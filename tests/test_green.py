"""One exact rule for DirectX's green (docs/conventions.md): stored as integers, the DirectX texel is the OpenGL
one flipped in the integer domain (255 - g, 65535 - g), so generate, convert, bake and encode agree bit for bit
and a conversion there and back gives the same bytes. The answers are the OpenGL outputs themselves, flipped by
NumPy here; nothing is compared with what the code computed by the same path."""

from __future__ import annotations

import numpy as np
import pytest

from normalkit.io import read_image, write_image

from .conftest import periodic_height
from .test_cli import run


@pytest.fixture(scope="module")
def height(tmp_path_factory):
    folder = tmp_path_factory.mktemp("green")
    h = periodic_height(96, seed=11)
    h[:16, :16] = 0.5  # a flat patch: its green is 128 (OpenGL) and 127 (DirectX)
    return write_image(folder / "h.png", np.round(h * 65535).astype(np.uint16))


def texels(path):
    return read_image(path).pixels


@pytest.mark.parametrize("extra", [[], ["--bits", "16"], ["--dither"], ["--detail", "medium"],
                                   ["--min-z", "0.6", "--kernel", "scharr"]])
def test_generate_directx_is_the_opengl_texels_flipped(tmp_path, height, extra):
    gl, dx = tmp_path / "gl.png", tmp_path / "dx.png"
    assert run("generate", str(height), "-o", str(gl), *extra)[0] == 0
    assert run("generate", str(height), "-o", str(dx), "--y", "directx", *extra)[0] == 0
    a, b = texels(gl), texels(dx)
    top = np.iinfo(a.dtype).max
    assert np.array_equal(b[..., 1], top - a[..., 1]) and np.array_equal(b[..., [0, 2]], a[..., [0, 2]])
    if not extra:
        assert (a[2:14, 2:14, 1] == 128).all() and (b[2:14, 2:14, 1] == 127).all()  # away from its rim
    # convert agrees with generate, both ways, byte for byte in the texels
    bits = str(top.bit_length())
    assert run("convert", str(gl), "-o", str(tmp_path / "c.png"), "--to", "directx", "--bits", bits)[0] == 0
    assert np.array_equal(texels(tmp_path / "c.png"), b)
    assert run("convert", str(dx), "-o", str(tmp_path / "back.png"), "--to", "opengl", "--bits", bits)[0] == 0
    assert np.array_equal(texels(tmp_path / "back.png"), a)


def test_encode_stores_the_same_texels(tmp_path, height):
    """rgba8 holds the 8-bit texels its blocks are encoded from, uncompressed: DirectX's are OpenGL's flipped."""
    from normalkit.io.ktx2 import read_ktx2

    gl = tmp_path / "gl.png"
    run("generate", str(height), "-o", str(gl))
    stored = {}
    for y in ("opengl", "directx"):
        out = tmp_path / f"{y}.ktx2"
        assert run("encode", str(gl), "-o", str(out), "--format", "rgba8", "--y", y)[0] == 0
        fmt, levels, meta = read_ktx2(out, max_pixels=1 << 20)
        assert fmt == "rgba8" and meta.get("normalkit:convention") == y
        stored[y] = np.frombuffer(levels[0].data, np.uint8).reshape(96, 96, 4)[..., :3]
    a, b = stored["opengl"], stored["directx"]
    assert np.array_equal(b[..., 1], 255 - a[..., 1]) and np.array_equal(b[..., [0, 2]], a[..., [0, 2]])
    assert np.abs(a.astype(int) - texels(gl)).max() <= 1  # the PNG's texels, renormalised


def test_bake_directx_is_the_opengl_texels_flipped(tmp_path):
    pytest.importorskip("embreex")
    from normalkit.bake.examples import panel_pair
    from normalkit.io import write_gltf
    from normalkit.scene import Instance, Scene

    high, low = panel_pair(resolution=64)
    for name, mesh in (("high", high), ("low", low)):
        write_gltf(tmp_path / f"{name}.glb", Scene(instances=[Instance(mesh, np.eye(4))]))
    outs = {}
    for y in ("opengl", "directx"):
        outs[y] = tmp_path / f"{y}.png"
        code, _, err = run("bake", "--high", str(tmp_path / "high.glb"), "--low", str(tmp_path / "low.glb"),
                           "-o", str(outs[y]), "--size", "64", "--y", y)
        assert code == 0, err
    a, b = texels(outs["opengl"]), texels(outs["directx"])
    assert np.array_equal(b[..., 1], 255 - a[..., 1]) and np.array_equal(b[..., [0, 2]], a[..., [0, 2]])
