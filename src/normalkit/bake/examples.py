"""High/low pairs made here, for tests, the demo and benchmarks (procedural, seeded, no files)."""

from __future__ import annotations

import numpy as np

from ..mesh import Mesh, plane, uv_sphere, vertex_normals


def bumpy_sphere_pair(*, low: tuple[int, int] = (12, 24), subdivisions: int = 6, bumps: int = 24,
                      amplitude: float = 0.04, seed: int = 3) -> tuple[Mesh, Mesh]:
    """(high, low): an icosphere (no seams) pushed out by smooth Gaussian bumps, and a coarse UV sphere whose
    UVs are inset into [0.04, 0.96]: islands that touch the texture's edge rely on REPEAT wrapping across
    the seam, where the two sides' tangent frames differ (a layout problem for any baker)."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    d = np.asarray(ico.vertices, np.float64)
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(bumps, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    r = 1.0 + amplitude * np.exp(-(1 - d @ centres.T) / 0.02).sum(axis=1) - amplitude / 2
    pos = d * r[:, None]
    faces = np.asarray(ico.faces)
    high = Mesh(positions=pos, faces=faces, normals=vertex_normals(pos, faces), name="bumpy_sphere_high")
    lo = uv_sphere(*low)
    return high, lo.with_(uvs=[0.04 + 0.92 * lo.uvs[0]], name="sphere_low")


def panel_pair(*, resolution: int = 512, size: float = 2.0, seed: int = 5) -> tuple[Mesh, Mesh]:
    """(high, low): a panel with bolts and grooves as a fine heightfield (2 * resolution**2 triangles),
    and the two-triangle plane it is baked onto."""
    n = resolution
    xs = np.linspace(-size / 2, size / 2, n + 1)
    gx, gy = np.meshgrid(xs, xs)
    h = np.zeros_like(gx)
    # grooves: smooth V-channels along a few lines
    for line in (-0.5, 0.0, 0.5):
        h -= 0.03 * np.exp(-((gx - line) / 0.025) ** 2)
        h -= 0.03 * np.exp(-((gy - line) / 0.025) ** 2)
    # bolts: rounded domes in the panels between the grooves
    rng = np.random.default_rng(seed)
    for cx in (-0.75, -0.25, 0.25, 0.75):
        for cy in (-0.75, -0.25, 0.25, 0.75):
            rr = 0.09 + 0.02 * float(rng.random())
            d2 = ((gx - cx) ** 2 + (gy - cy) ** 2) / rr**2
            h += 0.05 * np.sqrt(np.clip(1 - d2, 0, None)) ** 1.5
    pos = np.stack([gx, gy, h], -1).reshape(-1, 3)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    high = Mesh(positions=pos, faces=faces, normals=vertex_normals(pos, faces), name="panel_high")
    return high, plane(size, size).with_(name="panel_low")


def torus_pair(*, rings: int = 720, sides: int = 360, amplitude: float = 0.02, seed: int = 7) -> tuple[Mesh, Mesh]:
    """(high, low): a torus (major radius 1, minor 0.35) with ripples and dents along its normals (2 * rings *
    sides triangles), and a coarse torus of 48 x 24 quads: curved surfaces that occlude each other across the
    hole, for AO beside a peer."""
    from ..mesh import torus

    t = torus(1.0, 0.35, rings=rings, sides=sides)
    u, v = t.uvs[0][:, 0].astype(np.float64) * 2 * np.pi, t.uvs[0][:, 1].astype(np.float64) * 2 * np.pi
    rng = np.random.default_rng(seed)
    h = amplitude * np.sin(24 * u) * np.sin(6 * v)
    for cu, cv in rng.uniform(0, 2 * np.pi, (12, 2)):
        d2 = (np.angle(np.exp(1j * (u - cu))) / 0.12) ** 2 + (np.angle(np.exp(1j * (v - cv))) / 0.35) ** 2
        h -= 2 * amplitude * np.exp(-d2)
    assert t.normals is not None  # torus() makes them
    pos = t.positions + t.normals * h[:, None].astype(np.float32)
    high = Mesh(positions=pos, faces=t.faces, normals=vertex_normals(pos, t.faces), name="torus_high")
    return high, torus(1.0, 0.35).with_(name="torus_low")
