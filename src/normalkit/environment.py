"""Environments for image-based lighting: equirectangular radiance maps, made ready for the renderer once.

An environment is a (H, W, 3) float32 linear radiance map in equirectangular layout (+Y up; the image's
middle column looks down -Z, its top row at the zenith; the renderer's ``ibl.glsl`` reads it the same way).
:func:`prefilter` turns it into what the shader samples (the renderer does it once per environment):

* 9 spherical-harmonic coefficients of its irradiance (Ramamoorthi & Hanrahan 2001), for the diffuse lobe;
* a chain of GGX-prefiltered maps, level k for roughness k / (levels - 1), each half the size of the one
  before (level 0 is the map itself at 256 x 128), for the specular lobe. Each texel integrates the
  map's radiance weighted by D(h) n.l with v = n (Karis 2013's assumption) over every texel of the map with
  its solid angle: no sampling noise. Done as circular convolutions along the azimuth (FFT), all five levels
  take about 0.1 s, so nothing is cached on disk.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import NormalkitError
from .pbr import MIN_ROUGHNESS, d_ggx

BASE_SIZE = (256, 128)  #: (width, height) of level 0
LEVELS = 5  #: roughness 0, 0.25, 0.5, 0.75, 1
ENV_SUFFIXES = (".hdr", ".exr")


@dataclass
class Prefiltered:
    """What the shader samples: ``levels[k]`` (h_k, w_k, 3) float32 for roughness k / (len - 1); ``sh``
    (9, 3) float32, irradiance / pi in the SH basis (uniform radiance L gives sh[0] * 0.282095 = L)."""

    levels: list[NDArray]
    sh: NDArray
    name: str = ""


def directions(height: int, width: int) -> tuple[NDArray, NDArray]:
    """Unit directions (h, w, 3) of texel centres and their solid angles (h, w)."""
    theta = (np.arange(height) + 0.5) / height * np.pi  # from +Y
    phi = ((np.arange(width) + 0.5) / width - 0.5) * 2 * np.pi  # 0 at -Z, growing toward +X
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.sin(p), np.cos(t), -np.sin(t) * np.cos(p)], -1)
    solid = np.sin(t) * (np.pi / height) * (2 * np.pi / width)
    return d, solid


def studio_environment(width: int = 256) -> NDArray:
    """A neutral photographic studio, made procedurally: a soft grey dome brighter overhead, a darker floor,
    a large key softbox upper left, a fill to the right and a strip light overhead. Linear radiance,
    (width / 2, width, 3) float32; its mean radiance is about 0.4."""
    d, _ = directions(width // 2, width)
    y = d[..., 1]
    sky = 0.30 + 0.25 * np.clip(y, 0, 1)
    floor = 0.12 + 0.06 * np.clip(1 + y / 0.3, 0, 1)
    rad = np.where(y >= 0, sky, floor)

    def box(direction, radius_deg, radiance, softness=0.35):
        axis = np.asarray(direction, float) / np.linalg.norm(direction)
        angle = np.degrees(np.arccos(np.clip(d @ axis, -1, 1)))
        edge = radius_deg * softness
        return radiance * np.clip((radius_deg - angle) / edge, 0, 1)

    rad = rad + box((-0.6, 0.55, 0.6), 22, 2.2) + box((0.8, 0.25, 0.35), 28, 0.8) + box((0.0, 1.0, -0.2), 18, 1.2)
    return np.repeat(rad[..., None], 3, axis=2).astype(np.float32)


def _downsample(a: NDArray, width: int, height: int) -> NDArray:
    """Area-average an equirectangular map down to (height, width): each output texel is the mean of the
    source texels whose index falls in its span (whole or uneven factors alike)."""
    h, w, _ = a.shape
    rows, cols = np.arange(height) * h // height, np.arange(width) * w // width
    sums = np.add.reduceat(np.add.reduceat(a, rows, axis=0), cols, axis=1)
    counts = np.diff(np.append(rows, h))[:, None, None] * np.diff(np.append(cols, w))[None, :, None]
    return sums / counts


def _sh9(d: NDArray) -> NDArray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x, 1.092548 * x * y,
                     1.092548 * y * z, 0.315392 * (3 * z * z - 1), 1.092548 * x * z, 0.546274 * (x * x - y * y)], -1)


def _prefilter_level(src: NDArray, width: int, height: int, roughness: float) -> NDArray:
    """GGX-prefiltered radiance at (height, width): sum of L D(h) n.l dw over sum of D(h) n.l dw, v = n.

    The weight depends on n.l alone, and n.l between an output row and a source row depends on the azimuth
    difference alone, so each (output row, source row) pair is a circular convolution along the azimuth: done by
    FFT, it is the same sum as the brute-force one over every pair of texels, in milliseconds.
    """
    hs, ws, _ = src.shape
    if ws % width:
        raise NormalkitError(f"prefilter: source width {ws} is not a multiple of {width}")
    r = ws // width
    theta_n = (np.arange(height) + 0.5) / height * np.pi
    theta_s = (np.arange(hs) + 0.5) / hs * np.pi
    # output column c looks at azimuth 2 pi ((c + 0.5) / width - 0.5); source column m at 2 pi ((m + 0.5) / ws - 0.5):
    # their difference is 2 pi (q + (r - 1) / 2) / ws with q = r c - m
    dphi = 2 * np.pi * (np.arange(ws) + (r - 1) / 2) / ws
    cos_nl = (np.sin(theta_n)[:, None, None] * np.sin(theta_s)[None, :, None] * np.cos(dphi)[None, None, :]
              + np.cos(theta_n)[:, None, None] * np.cos(theta_s)[None, :, None])  # (height, hs, ws)
    alpha = max(roughness, MIN_ROUGHNESS) ** 2
    solid = np.sin(theta_s) * (np.pi / hs) * (2 * np.pi / ws)
    w = np.where(cos_nl > 0, d_ggx(alpha, np.sqrt(np.clip((1 + cos_nl) / 2, 0, 1))) * cos_nl, 0.0)
    w *= solid[None, :, None]
    spectrum = np.fft.rfft(w, axis=2)  # (height, hs, ws // 2 + 1)
    radiance = np.fft.rfft(src.astype(np.float64), axis=1)  # (hs, ws // 2 + 1, 3)
    total = np.einsum("ijk,jkc->ikc", spectrum, radiance)
    full = np.fft.irfft(total, n=ws, axis=1)  # (height, ws, 3): the convolution at every source column
    return full[:, ::r] / w.sum((1, 2))[:, None, None]


def prefilter(radiance: NDArray, *, name: str = "") -> Prefiltered:
    """Prepare an equirectangular radiance map for the renderer (see the module's notes)."""
    a = np.ascontiguousarray(radiance, np.float32)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[1] != 2 * a.shape[0] or a.shape[0] < 8:
        raise NormalkitError(f"environment {name}: expected an equirectangular RGB map twice as wide as high "
                             f"(at least 16x8), got shape {a.shape}")
    if not np.isfinite(a).all() or (a < 0).any():
        raise NormalkitError(f"environment {name}: radiance must be finite and >= 0")
    w0, h0 = BASE_SIZE
    if a.shape[0] >= h0:
        base = _downsample(a.astype(np.float64), w0, h0)
    else:  # a small map: nearest texel up to level 0's size
        rows, cols = np.arange(h0) * a.shape[0] // h0, np.arange(w0) * a.shape[1] // w0
        base = a.astype(np.float64)[rows][:, cols]
    d, solid = directions(*base.shape[:2])
    sh = np.einsum("hwk,hwc,hw->kc", _sh9(d), base, solid)  # L_lm
    band = np.array([np.pi] + [2 * np.pi / 3] * 3 + [np.pi / 4] * 5)  # convolution with the clamped cosine
    sh = sh * band[:, None] / np.pi
    levels = [base]
    for k in range(1, LEVELS):  # each level from the full-resolution map
        levels.append(_prefilter_level(base, max(w0 >> k, 2), max(h0 >> k, 1), k / (LEVELS - 1)))
    return Prefiltered([lv.astype(np.float32) for lv in levels], sh.astype(np.float32), name)


def uniform_environment(radiance: float = 1.0) -> NDArray:
    """A map of one radiance everywhere: the white furnace."""
    h, w = BASE_SIZE[1], BASE_SIZE[0]
    return np.full((h, w, 3), radiance, np.float32)


def read_environment(path: str | os.PathLike) -> NDArray:
    """An equirectangular .hdr (Radiance RGBE) or .exr file as linear radiance (H, W, 3) float32."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ENV_SUFFIXES:
        raise NormalkitError(f"{p}: an environment is an equirectangular .hdr or .exr file")
    if not p.is_file():
        raise NormalkitError(f"{p}: {'is a folder, not a file' if p.is_dir() else 'no such file'}")
    from .io.images import _check_size, default_max_pixels

    if suffix == ".exr":
        from .io import read_image

        a = np.asarray(read_image(p).pixels, np.float32)
    else:
        blob = p.read_bytes()
        if not (blob.startswith(b"#?RADIANCE") or blob.startswith(b"#?RGBE")):
            raise NormalkitError(f"{p}: not a Radiance .hdr file (no #?RADIANCE header)")
        head = blob[:65536].split(b"\n\n", 1)
        size_line = head[1].split(b"\n", 1)[0].split() if len(head) == 2 else []
        if len(size_line) != 4 or size_line[0] != b"-Y" or size_line[2] != b"+X":
            raise NormalkitError(f"{p}: unsupported .hdr layout (expected '-Y H +X W')")
        try:
            height, width = int(size_line[1]), int(size_line[3])
        except ValueError:
            raise NormalkitError(f"{p}: damaged .hdr header") from None
        _check_size(p, width, height, default_max_pixels())
        import cv2

        img = cv2.imdecode(np.frombuffer(blob, np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None or img.ndim != 3 or img.shape[:2] != (height, width):
            raise NormalkitError(f"{p}: not a readable .hdr file")
        a = img[..., ::-1].astype(np.float32)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    a = a[..., :3] if a.shape[2] >= 3 else np.repeat(a[..., :1], 3, axis=2)
    h, w = a.shape[:2]
    if w != 2 * h:
        raise NormalkitError(f"{p}: an equirectangular map is twice as wide as high, this one is {w}x{h}")
    if not np.isfinite(a).all() or (a < 0).any():
        raise NormalkitError(f"{p}: holds negative, NaN or infinite radiance")
    return np.ascontiguousarray(a)
