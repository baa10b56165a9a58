"""Environments for image-based lighting: equirectangular radiance maps, made ready for the renderer once.

An environment is a (H, W, 3) float32 linear radiance map in equirectangular layout (+Y up; the image's
middle column looks down -Z, its top row at the zenith; the renderer's ``ibl.glsl`` reads it the same way).
:func:`prefilter` turns it into what the shader samples, and caches that on disk by the map's hash:

* 9 spherical-harmonic coefficients of its irradiance (Ramamoorthi & Hanrahan 2001), for the diffuse lobe;
* a chain of GGX-prefiltered maps, level k for roughness k / (levels - 1), each half the size of the one
  before (level 0 is the map itself at 256 x 128), for the specular lobe. Each texel integrates the
  map's radiance weighted by D(h) n.l with v = n (Karis 2013's assumption), by brute force over the map's
  texels with their solid angles: no sampling noise, the same numbers each time.
"""

from __future__ import annotations

import hashlib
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
_VERSION = 1  # bump when the prefiltering changes: old cache files are then ignored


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
    """Area-average an equirectangular map to (height, width) (whole-number factors)."""
    h, w, _ = a.shape
    if (h, w) == (height, width):
        return a
    if h % height == 0 and w % width == 0:
        return a.reshape(height, h // height, width, w // width, -1).mean((1, 3))
    rows = (np.arange(height + 1) * h) // height  # uneven factors: average the texels each output covers
    cols = (np.arange(width + 1) * w) // width
    out = np.empty((height, width, a.shape[2]))
    for i in range(height):
        band = a[rows[i]:max(rows[i + 1], rows[i] + 1)].mean(0)
        for j in range(width):
            out[i, j] = band[cols[j]:max(cols[j + 1], cols[j] + 1)].mean(0)
    return out


def _sh9(d: NDArray) -> NDArray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x, 1.092548 * x * y,
                     1.092548 * y * z, 0.315392 * (3 * z * z - 1), 1.092548 * x * z, 0.546274 * (x * x - y * y)], -1)


def _prefilter_level(src: NDArray, width: int, height: int, roughness: float) -> NDArray:
    """GGX-prefiltered radiance at (height, width): sum of L D(h) n.l dw over sum of D(h) n.l dw, v = n."""
    ld, lw = directions(*src.shape[:2])
    ld, lw, rad = ld.reshape(-1, 3), lw.reshape(-1), src.reshape(-1, 3).astype(np.float64)
    nd, _ = directions(height, width)
    nd = nd.reshape(-1, 3)
    alpha = max(roughness, MIN_ROUGHNESS) ** 2
    out = np.empty((len(nd), 3))
    for start in range(0, len(nd), 512):
        c = nd[start:start + 512] @ ld.T  # n.l
        w = np.where(c > 0, d_ggx(alpha, np.sqrt(np.clip((1 + c) / 2, 0, 1))) * c, 0.0) * lw
        out[start:start + 512] = (w @ rad) / np.maximum(w.sum(1, keepdims=True), 1e-300)
    return out.reshape(height, width, 3)


def _cache_dir() -> Path:
    root = os.environ.get("NORMALKIT_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "normalkit")
    return Path(root) / "environments"


def prefilter(radiance: NDArray, *, name: str = "", cache: bool = True) -> Prefiltered:
    """Prepare an equirectangular radiance map for the renderer (see the module's notes); cached on disk."""
    a = np.ascontiguousarray(radiance, np.float32)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[1] != 2 * a.shape[0] or a.shape[0] < 8:
        raise NormalkitError(f"environment {name}: expected an equirectangular RGB map twice as wide as high "
                             f"(at least 16x8), got shape {a.shape}")
    if not np.isfinite(a).all() or (a < 0).any():
        raise NormalkitError(f"environment {name}: radiance must be finite and >= 0")
    key = hashlib.sha256(a.tobytes() + repr((a.shape, _VERSION, BASE_SIZE, LEVELS)).encode()).hexdigest()[:32]
    path = _cache_dir() / f"{key}.npz"
    if cache and path.is_file():
        try:
            with np.load(path) as z:
                return Prefiltered([z[f"level{k}"] for k in range(LEVELS)], z["sh"], name)
        except Exception:  # a damaged cache file is made again
            pass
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
    for k in range(1, LEVELS):
        w, h = max(w0 >> k, 2), max(h0 >> k, 1)
        src = _downsample(base, max(w * 2, 64), max(h * 2, 32)) if k > 1 else _downsample(base, w0 // 2, h0 // 2)
        levels.append(_prefilter_level(src, w, h, k / (LEVELS - 1)))
    out = Prefiltered([lv.astype(np.float32) for lv in levels], sh.astype(np.float32), name)
    if cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
            arrays: dict[str, NDArray] = {"sh": out.sh, **{f"level{k}": lv for k, lv in enumerate(out.levels)}}
            np.savez(tmp, **arrays)  # type: ignore[arg-type]
            os.replace(tmp, path)
        except OSError:  # a read-only cache only costs time
            pass
    return out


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
        raise NormalkitError(f"{p}: no such file")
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
