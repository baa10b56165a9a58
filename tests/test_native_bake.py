"""The baker's compiled kernels against their numba twins, through whole bakes: every kernel of native/ that
the bake calls is swapped for its twin (tests/twins/bake_*.py) and the maps must be the same bytes, with and
without a cage, both frame rules, supersampled, with every map that casts rays of its own."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("embreex")

from normalkit import _native  # noqa: E402

from .twins import bake_kernels, bake_maps, bake_raster, bake_rays  # noqa: E402

TWINS = {
    "bake_surface": bake_kernels.surface_kernel, "bake_normal_at": bake_kernels.normal_at_kernel,
    "bake_to_tangent": bake_kernels.to_tangent_kernel, "bake_normalize": bake_kernels.normalize_kernel,
    "bake_hit_values": bake_kernels.hit_values_kernel, "bake_scatter_add": bake_kernels.scatter_add_kernel,
    "bake_mean": bake_kernels.mean_kernel, "rasterize": bake_raster._rasterize, "closest": bake_rays._closest,
    "hemisphere": bake_maps.hemisphere_kernel, "occlusion": bake_maps.occlusion_kernel,
    "distance": bake_maps.distance_kernel, "curvature_sums": bake_maps._curvature_sums,
    "curvature_solve": bake_maps._curvature_solve,
}


def _bakes() -> dict:
    from normalkit.bake import MapSettings, bake_normals
    from normalkit.bake.examples import bumpy_sphere_pair
    from normalkit.tangents import compute_tangents

    high, low = bumpy_sphere_pair(subdivisions=4)
    low, _ = compute_tangents(low)
    maps = MapSettings(maps=("height", "curvature", "object_normals", "ao", "bent_normals", "thickness"), rays=8)
    out = {}
    for name, kw in (("extrusion", dict(extrusion=0.1, max_distance=0.2)),
                     ("cage", dict(cage=low.with_(positions=low.positions * 1.1), max_distance=0.2)),
                     ("short", dict(extrusion=0.005, max_distance=0.005))):  # misses: the nearest-point fill
        for frame in ("mikktspace", "orthonormal"):
            r = bake_normals(high, low, size=40, samples=2, frame=frame, maps=maps, **kw)
            out[(name, frame)] = (r.normals.tobytes(), r.miss.tobytes(), {k: v.tobytes() for k, v in r.maps.items()})
    return out


def test_a_bake_is_the_same_bytes_with_the_numba_twins(monkeypatch):
    native = _bakes()
    assert any(np.frombuffer(m, bool).any() for _, m, _ in native.values())  # the closest-point path ran
    called = set()
    for name, twin in TWINS.items():
        def counted(*args, twin=twin, name=name):
            called.add(name)
            return twin(*args)

        monkeypatch.setattr(_native, name, counted)
    assert _bakes() == native
    assert called == set(TWINS)  # every twin ran: the comparison is of the two implementations
