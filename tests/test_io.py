import numpy as np
import pytest
from PIL import Image as PILImage

from normalkit.conventions import GreenChannel
from normalkit.errors import NormalkitError
from normalkit.io import read_image, read_normal_map, write_image, write_normal_map


def pixels(shape, dtype, seed=0):
    hi = np.iinfo(dtype).max
    return np.random.default_rng(seed).integers(0, hi + 1, shape, dtype=np.int64).astype(dtype)


@pytest.mark.parametrize("shape", [(17, 23), (17, 23, 2), (17, 23, 3), (17, 23, 4)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_png_round_trips_exactly(tmp_path, shape, dtype):
    a = pixels(shape, dtype)
    p = write_image(tmp_path / "a.png", a)
    assert np.array_equal(read_image(p).pixels, a)


def test_our_png_is_read_identically_by_pillow(tmp_path):
    a = pixels((40, 50, 3), np.uint8, seed=2)
    for level in (0, 1, 6, 9):
        p = write_image(tmp_path / f"l{level}.png", a, compression=level)
        assert np.array_equal(np.asarray(PILImage.open(p)), a)


def test_large_png_uses_parallel_deflate_and_still_decodes(tmp_path):
    a = pixels((700, 1200, 3), np.uint8, seed=3)  # > 1 MiB of scanlines: several deflate segments
    p = write_image(tmp_path / "big.png", a)
    assert np.array_equal(np.asarray(PILImage.open(p)), a)


def test_float_formats_round_trip(tmp_path):
    a = np.random.default_rng(0).normal(size=(9, 11, 3)).astype(np.float32)
    for suffix in (".exr", ".npy"):
        p = write_image(tmp_path / f"f{suffix}", a)
        assert np.array_equal(read_image(p).pixels, a)


def test_tga_and_tiff(tmp_path):
    a8 = pixels((12, 13, 3), np.uint8)
    assert np.array_equal(read_image(write_image(tmp_path / "a.tga", a8)).pixels, a8)
    a16 = pixels((12, 13, 3), np.uint16)
    assert np.array_equal(read_image(write_image(tmp_path / "a.tif", a16)).pixels, a16)


def test_jpeg_reads(tmp_path):
    PILImage.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(tmp_path / "a.jpg", quality=95)
    img = read_image(tmp_path / "a.jpg")
    assert img.pixels.shape == (8, 8, 3) and abs(int(img.pixels.mean()) - 200) <= 2


@pytest.mark.parametrize("suffix", [".png", ".exr"])
@pytest.mark.parametrize("y", ["opengl", "directx"])
def test_convention_tag_is_stored_and_applied(tmp_path, suffix, y):
    n = np.zeros((4, 4, 3), np.float32)
    n[..., 1], n[..., 2] = 0.6, 0.8
    p = write_normal_map(tmp_path / f"n{suffix}", n, y=y)
    back, declared = read_normal_map(p)
    assert declared == GreenChannel(y)
    assert np.allclose(back, n, atol=0.01)  # converted back to Y+ whatever the file holds
    raw, _ = read_normal_map(p, y="opengl")  # as stored
    assert np.sign(raw[0, 0, 1]) == (1 if y == "opengl" else -1)


def test_flat_normal_map_file_is_128_128_255(tmp_path):
    n = np.zeros((3, 3, 3), np.float32)
    n[..., 2] = 1
    p = write_normal_map(tmp_path / "f.png", n)
    assert (np.asarray(PILImage.open(p)) == (128, 128, 255)).all()


def test_refuses_to_overwrite_unless_asked(tmp_path):
    a = pixels((4, 4), np.uint8)
    p = write_image(tmp_path / "a.png", a)
    with pytest.raises(NormalkitError, match="already exists"):
        write_image(p, a + 1)
    assert np.array_equal(read_image(p).pixels, a)
    write_image(p, a + 1, overwrite=True)
    assert np.array_equal(read_image(p).pixels, a + 1)


def test_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(NormalkitError):
        write_image(tmp_path / "a.png", np.zeros((4, 4), np.float32))  # float into PNG
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("make, match", [
    (lambda p: p.write_bytes(b""), "empty"),
    (lambda p: p.write_bytes(b"this is not an image at all"), "PNG"),
])
def test_bad_png_files(tmp_path, make, match):
    p = tmp_path / "bad.png"
    make(p)
    with pytest.raises(NormalkitError, match=match) as info:
        read_image(p)
    assert str(p) in str(info.value)


def test_truncated_png(tmp_path):
    good = write_image(tmp_path / "g.png", pixels((64, 64, 3), np.uint8))
    cut = tmp_path / "cut.png"
    cut.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(NormalkitError, match="cut.png"):
        read_image(cut)


def test_missing_file_and_unknown_suffix(tmp_path):
    with pytest.raises(NormalkitError, match="no such file"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "x.bmpx").write_bytes(b"1")
    with pytest.raises(NormalkitError, match="suffix"):
        read_image(tmp_path / "x.bmpx")


def test_pixel_limit_is_checked_before_decoding(tmp_path, monkeypatch):
    p = write_image(tmp_path / "a.png", pixels((100, 100), np.uint8))
    with pytest.raises(NormalkitError, match="over the limit"):
        read_image(p, max_pixels=9999)
    monkeypatch.setenv("NORMALKIT_MAX_PIXELS", "100")
    with pytest.raises(NormalkitError, match="over the limit"):
        read_image(p)
    q = write_image(tmp_path / "a.tif", pixels((100, 100), np.uint16))
    with pytest.raises(NormalkitError, match="over the limit"):
        read_image(q)


@pytest.mark.parametrize("suffix", [".npy", ".exr"])
def test_nan_and_inf_are_rejected(tmp_path, suffix):
    a = np.zeros((4, 4, 3), np.float32)
    a[1, 2, 0] = np.nan
    a[0, 0, 1] = np.inf
    p = write_image(tmp_path / f"a{suffix}", a)
    with pytest.raises(NormalkitError, match="2 NaN or inf"):
        read_image(p)


def test_corrupt_exr(tmp_path):
    p = tmp_path / "a.exr"
    p.write_bytes(b"v/1\x01garbage")
    with pytest.raises(NormalkitError, match="a.exr"):
        read_image(p)


def test_written_files_get_the_usual_mode(tmp_path):
    import os
    import stat

    mask = os.umask(0o022)
    try:
        p = write_image(tmp_path / "m.png", pixels((4, 4), np.uint8))
    finally:
        os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o644


def test_png_blocks_join_into_one_zlib_stream():
    """The writer deflates blocks of rows in threads; the joined stream and its combined Adler-32 are what
    zlib itself reads back (and the combine rule equals zlib's checksum of the concatenation)."""
    import zlib

    from normalkit.io.png import adler32_combine, encode_png

    rng = np.random.default_rng(3)
    for a, b in ((b"", b"x"), (b"abc", b""), (rng.bytes(70000), rng.bytes(123457))):
        assert adler32_combine(zlib.adler32(a), zlib.adler32(b), len(b)) == zlib.adler32(a + b)
    img = rng.integers(0, 65536, (1500, 400, 3), dtype=np.uint16)
    blob = encode_png(img, compression=1)
    import cv2

    back = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_UNCHANGED)[..., ::-1]
    assert np.array_equal(back, img)
    import struct

    pos, idat = 8, b""
    while pos < len(blob):
        length, kind = struct.unpack(">I4s", blob[pos:pos + 8])
        idat += blob[pos + 8:pos + 8 + length] if kind == b"IDAT" else b""
        pos += 12 + length
    assert len(zlib.decompress(idat)) == 1500 * (400 * 6 + 1)  # zlib checks the combined Adler-32
