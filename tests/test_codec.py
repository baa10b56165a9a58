import numpy as np
import pytest

from normalkit.codec import decode, encode, reconstruct_z, renormalize
from normalkit.errors import NormalkitError

from .conftest import angle_deg


def flat(h=4, w=5):
    n = np.zeros((h, w, 3), np.float32)
    n[..., 2] = 1
    return n


def test_flat_encodes_to_128_128_255():
    assert (encode(flat()) == (128, 128, 255)).all()
    assert (encode(flat(), bits=16) == (32768, 32768, 65535)).all()


def test_encode_rounds_half_up_and_clips():
    n = np.array([[[-1.0, 1.0, 2.0], [-2.0, 0.0, 0.0]]], np.float32)
    assert encode(n).tolist() == [[[0, 255, 255], [0, 128, 128]]]


def test_8_bit_round_trip_error_is_below_half_a_step():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(64, 64, 3)).astype(np.float32)
    v[..., 2] = np.abs(v[..., 2])
    v = renormalize(v)
    err8 = angle_deg(decode(encode(v)), v)
    err16 = angle_deg(decode(encode(v, bits=16)), v)
    assert err8.max() < 0.6  # half an 8-bit step is 1/255 -> at most ~0.39 deg per axis
    assert err16.max() < 0.01


def test_dither_is_unbiased_and_reproducible():
    n = np.zeros((256, 256, 3), np.float32)
    n[..., 0] = 0.3
    n[..., 2] = np.sqrt(1 - 0.09)
    a, b = encode(n, dither=True, seed=3), encode(n, dither=True, seed=3)
    assert (a == b).all()
    mean = a[..., 0].mean() / 255 * 2 - 1
    assert abs(mean - 0.3) < 1e-3
    assert len(np.unique(a[..., 0])) > 1


def test_reconstruct_z_from_two_channels():
    v = renormalize(np.array([[[0.3, -0.4, 0.8]]], np.float32))
    z = reconstruct_z(v[..., :2])
    assert np.allclose(z, v, atol=1e-6)
    two = encode(v)[..., :2]
    assert angle_deg(decode(two), v).max() < 0.6


def test_bad_shapes_and_bits_are_named():
    with pytest.raises(NormalkitError, match="bits"):
        encode(flat(), bits=12)
    with pytest.raises(NormalkitError, match="texels"):
        decode(np.zeros((4, 4), np.uint8))


def test_the_compiled_renormalize_gives_the_numpy_expressions_bits():
    """Large maps are renormalised by one compiled pass (native/kernels.cpp's renormalize): the same bits
    as the NumPy expression it replaces (a Fortran-ordered copy still takes that path), edge cases included."""
    import warnings

    from normalkit._native import renormalize as renormalize_kernel

    rng = np.random.default_rng(11)
    n = rng.standard_normal((300, 256, 3)).astype(np.float32)
    n[0, :6] = [(0, 0, 0), (1e-13, 0, 0), (3e38, 3e38, 1), (np.nan, 0, 0), (1e-7, 1e-7, 1e-7), (-0.0, 0, 0)]
    n[1] *= np.float32(1e-20)
    n[2] *= np.float32(1e19)  # squares overflow float32: the float64 length
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        by_numpy = renormalize(np.asfortranarray(n))
    out = np.empty_like(n)
    renormalize_kernel(n, out)
    assert np.array_equal(out.view(np.uint32), by_numpy.view(np.uint32))
    assert np.array_equal(renormalize(n).view(np.uint32), by_numpy.view(np.uint32))  # the path large maps take
