"""glTF 2.0 metallic-roughness in NumPy: the twin of ``render/shaders/brdf.glsl``, ``ibl.glsl`` and
``tonemap.glsl``, for tests and for the tables the renderer uploads (the split-sum BRDF table).

Appendix B of the glTF 2.0 specification, with alpha = roughness^2:

    D(h)   = alpha^2 / (pi ((n.h)^2 (alpha^2 - 1) + 1)^2)                        Trowbridge-Reitz / GGX
    V      = 0.5 / (n.l sqrt((n.v)^2 (1 - alpha^2) + alpha^2) + n.v sqrt((n.l)^2 (1 - alpha^2) + alpha^2))
    F(f0)  = f0 + (1 - f0) (1 - v.h)^5                                           Schlick
    f      = (1 - m) [(1 - F(0.04)) base / pi + F(0.04) D V] + m F(base) D V
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import NDArray

MIN_ROUGHNESS = 0.045  #: shared with three.js and Filament: a punctual light on a mirror still has a highlight


def d_ggx(alpha, nh):
    a2 = np.asarray(alpha, np.float64) ** 2
    f = np.asarray(nh, np.float64) ** 2 * (a2 - 1) + 1
    return a2 / (np.pi * f * f)


def v_smith_ggx_correlated(alpha, nl, nv):
    a2 = np.asarray(alpha, np.float64) ** 2
    nl, nv = np.asarray(nl, np.float64), np.asarray(nv, np.float64)
    gv = nl * np.sqrt(nv * nv * (1 - a2) + a2)
    gl = nv * np.sqrt(nl * nl * (1 - a2) + a2)
    return 0.5 / np.maximum(gv + gl, 1e-7)


def f_schlick(f0, vh):
    x = np.clip(1 - np.asarray(vh, np.float64), 0, 1)
    return np.asarray(f0, np.float64) + (1 - np.asarray(f0, np.float64)) * x**5


def brdf_lobes(n: NDArray, v: NDArray, light: NDArray, base, metallic: float, roughness: float
               ) -> tuple[NDArray, NDArray]:
    """(diffuse, specular) of one light of unit radiance from ``l``, times n.l: (..., 3) each.

    ``n``, ``v``, ``light`` are unit vectors (..., 3) (v toward the eye, light toward the light).
    """
    n, v, l = (np.asarray(a, np.float64) for a in (n, v, light))  # noqa: E741 - the BRDF's own letter
    base = np.asarray(base, np.float64)[..., :3]
    r = float(np.clip(roughness, MIN_ROUGHNESS, 1.0))
    alpha = r * r
    nl = np.clip((n * l).sum(-1), 0, 1)[..., None]
    nv = np.clip((n * v).sum(-1), 0, 1)[..., None]
    h = l + v
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    nh = np.clip((n * h).sum(-1), 0, 1)[..., None]
    vh = np.clip((v * h).sum(-1), 0, 1)[..., None]
    f0 = 0.04 * (1 - metallic) + base * metallic
    spec = f_schlick(f0, vh) * d_ggx(alpha, nh) * v_smith_ggx_correlated(alpha, nl, nv) * nl
    diff = base * (1 - metallic) * (1 - f_schlick(0.04, vh)) / np.pi * nl
    lit = nl > 0
    return np.where(lit, diff, 0.0), np.where(lit, spec, 0.0)


def hammersley(count: int) -> NDArray:
    """(count, 2) low-discrepancy points in [0, 1)^2 (radical inverse in base 2)."""
    i = np.arange(count, dtype=np.uint64)
    bits = i.copy()
    bits = ((bits << np.uint64(16)) | (bits >> np.uint64(16))) & np.uint64(0xFFFFFFFF)
    for shift, mask in ((1, 0x55555555), (2, 0x33333333), (4, 0x0F0F0F0F), (8, 0x00FF00FF)):
        m = np.uint64(mask)
        bits = (((bits & m) << np.uint64(shift)) | ((bits >> np.uint64(shift)) & m)) & np.uint64(0xFFFFFFFF)
    return np.stack([(i.astype(np.float64) + 0.5) / count, bits.astype(np.float64) / 2.0**32], axis=1)


@cache
def brdf_lut(size: int = 32, samples: int = 1024) -> NDArray:
    """The split-sum table (Karis 2013): (size, size, 2) float32, rows roughness, columns n.v, texel centres.

    For each (n.v, roughness): A, B with the directional albedo of the specular lobe = f0 A + B (f90 = 1),
    by GGX importance sampling of the same D and V as :func:`brdf_lobes`.
    """
    nv = (np.arange(size) + 0.5) / size
    rough = np.clip((np.arange(size) + 0.5) / size, MIN_ROUGHNESS, 1.0)
    alpha = (rough**2)[:, None, None]  # (R, 1, 1)
    xi = hammersley(samples)
    # half vectors around n = z, GGX-distributed: cos^2 theta_h = (1 - u) / (1 + (alpha^2 - 1) u)
    u, phi = xi[:, 0][None, None, :], 2 * np.pi * xi[:, 1][None, None, :]
    cos_h = np.sqrt((1 - u) / (1 + (alpha**2 - 1) * u))
    sin_h = np.sqrt(1 - cos_h**2)
    hx, hz = sin_h * np.cos(phi), cos_h
    vx, vz = np.sqrt(1 - nv**2)[None, :, None], nv[None, :, None]  # v in the xz plane
    vh = vx * hx + vz * hz
    lz = 2 * vh * hz - vz  # l = reflect(-v, h): its z is n.l
    nl, vh_c = np.clip(lz, 0, 1), np.clip(vh, 0, 1)
    g = v_smith_ggx_correlated(alpha, nl, vz) * 4 * nl * vh_c / np.maximum(hz, 1e-12)  # f n.l / pdf over F
    g = np.where(lz > 0, g, 0.0)
    fc = (1 - vh_c) ** 5
    a = (g * (1 - fc)).mean(-1)
    b = (g * fc).mean(-1)
    return np.stack([a, b], -1).astype(np.float32)


def tonemap_neutral(c: NDArray) -> NDArray:
    """Khronos PBR Neutral (three.js's NeutralToneMapping), per pixel (..., 3)."""
    c = np.asarray(c, np.float64).copy()
    x = c.min(-1, keepdims=True)
    c -= np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    peak = c.max(-1, keepdims=True)
    start, d = 0.8 - 0.04, 0.2 + 0.04
    new_peak = 1 - d * d / (peak + d - start)
    scaled = c * new_peak / np.where(peak > 0, peak, 1)
    g = 1 - 1 / (0.15 * (peak - new_peak) + 1)
    out = scaled * (1 - g) + new_peak * g
    return np.where(peak < start, c, out)


def tonemap_aces(c: NDArray) -> NDArray:
    """three.js's ACESFilmicToneMapping (Stephen Hill's fit of the RRT and ODT, exposure / 0.6), per pixel."""
    to_ap1 = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
    from_ap1 = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])
    v = (np.asarray(c, np.float64) / 0.6) @ to_ap1.T
    v = (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)
    return np.clip(v @ from_ap1.T, 0, 1)


def energy_compensation(f0, nv: float, roughness: float) -> NDArray:
    """The factor ``--energy-compensation`` puts on the specular lobe (brdf.glsl): ``1 + f0 (1 / E - 1)`` with
    E the directional albedo of a white metal at (n.v, roughness), here by quadrature (the shader reads it from
    the split-sum table). A white metal's specular then reflects all it receives."""
    e = float(directional_albedo(nv, (1.0, 1.0, 1.0), 1.0, roughness)[0])
    return 1.0 + np.asarray(f0, float) * (1.0 / max(e, 1e-4) - 1.0)


def directional_albedo(nv: float, base, metallic: float, roughness: float, n_theta: int = 256,
                       n_phi: int = 256) -> NDArray:
    """The fraction of light the BRDF reflects for a view at n.v (both lobes), by quadrature over the
    hemisphere of light directions: <= 1 for an energy-conserving BRDF, at every angle."""
    t = (np.arange(n_theta) + 0.5) / n_theta * (np.pi / 2)
    p = (np.arange(n_phi) + 0.5) / n_phi * (2 * np.pi)
    tt, pp = np.meshgrid(t, p, indexing="ij")
    light = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    v = np.broadcast_to(np.array([np.sqrt(max(1 - nv * nv, 0)), 0, nv]), light.shape)
    n = np.broadcast_to(np.array([0.0, 0, 1]), light.shape)
    diff, spec = brdf_lobes(n, v, light, base, metallic, roughness)
    dw = np.sin(tt)[..., None] * (np.pi / 2 / n_theta) * (2 * np.pi / n_phi)
    return ((diff + spec) * dw).sum((0, 1))
