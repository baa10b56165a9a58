import json

import numpy as np
import pytest

from normalkit.bake import bake_normals, rasterize_uv, verify_bake
from normalkit.bake.examples import bumpy_sphere_pair, panel_pair
from normalkit.codec import decode, encode
from normalkit.errors import NormalkitError
from normalkit.frame import perturb_normal, to_tangent_space
from normalkit.mesh import Mesh, cube, plane, uv_sphere
from normalkit.tangents import compute_tangents

pytest.importorskip("embreex")


@pytest.fixture(scope="module")
def sphere_bake():
    high, low = bumpy_sphere_pair()
    low, _ = compute_tangents(low)
    kw = {"extrusion": 0.1, "max_distance": 0.2}
    return high, low, kw, bake_normals(high, low, size=512, **kw)


def test_float_bake_meets_the_documented_quality(sphere_bake):
    """The bake check of docs/conventions.md at 1M points: mean < 0.05, p99 < 0.2, max near borders < 1 degree."""
    high, low, kw, res = sphere_bake
    v = verify_bake(res.normals, high, low, points=1_000_000, **kw)
    assert res.report.misses == 0 and res.report.fallbacks == {"outward": 0, "nearest": 0}
    assert v.mean_deg < 0.05 and v.p99_deg < 0.2 and v.border_max_deg < 1.0, v
    assert v.border_points > 1000  # the seam and pole borders were measured


def test_8_bit_bake_meets_guide_quality(sphere_bake):
    high, low, kw, res = sphere_bake
    texels = decode(encode(res.normals), normalize=False)
    v = verify_bake(texels, high, low, points=300_000, **kw)
    assert v.mean_deg < 0.15, v


def test_inverse_frame_rule_is_exact():
    rng = np.random.default_rng(0)
    vn, vt = rng.normal(size=(1000, 3)), rng.normal(size=(1000, 3))
    w = np.where(rng.random(1000) < 0.5, -1.0, 1.0)
    n = rng.normal(size=(1000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for frame in ("mikktspace", "orthonormal"):
        back = perturb_normal(vn, vt, w, to_tangent_space(vn, vt, w, n, frame=frame), frame=frame)
        assert np.allclose(back, n, atol=1e-9)


def mirrored_pair():
    """A bumpy heightfield over a plane whose left half has mirrored UVs (w = -1 there)."""
    high, _ = panel_pair(resolution=200)
    low = plane(2.0, 2.0, segments=(2, 1))
    uv = low.uvs[0].copy()
    left = low.positions[:, 0] < -1e-6
    uv[:, 0] = np.where(low.positions[:, 0] < 1e-6, 0.5 - 0.45 * low.positions[:, 0], 0.5 + 0.45 * low.positions[:, 0])
    uv[:, 1] = 0.05 + 0.9 * uv[:, 1]
    low, _ = compute_tangents(low.with_(uvs=[uv]))
    assert left.any() and (low.tangents[:, 3] < 0).any() and (low.tangents[:, 3] > 0).any()
    return high, low


def test_mirrored_uvs_bake_right_and_check_fails_for_wrong_maps():
    high, low = mirrored_pair()
    kw = {"extrusion": 0.1, "max_distance": 0.1}
    res = bake_normals(high, low, size=256, **kw)
    good = verify_bake(res.normals, high, low, points=200_000, **kw)
    # the high-poly's normals vary at its triangle scale, so this pair is not as smooth as the sphere
    assert good.mean_deg < 1.0
    flipped = res.normals * np.array([1, -1, 1], np.float32)
    assert verify_bake(flipped, high, low, points=200_000, **kw).mean_deg > 5 * good.mean_deg + 1.0
    ignore_w = low.with_(tangents=np.concatenate([low.tangents[:, :3], np.ones((len(low.tangents), 1))], 1))
    assert verify_bake(res.normals, high, ignore_w, points=200_000, **kw).mean_deg > 5 * good.mean_deg + 1.0


def test_cube_atlas_with_hard_edges_and_a_high_poly_of_several_meshes():
    import trimesh

    low, _ = compute_tangents(cube(2.0, atlas=True))
    parts = []  # a slightly inflated cube made of six separate face grids: "several files"
    for k in range(6):
        face = trimesh.creation.box(extents=(2.1, 2.1, 2.1)).subdivide().subdivide().subdivide()
        pos = np.asarray(face.vertices)
        f = np.asarray(face.faces)
        fn = face.face_normals
        main = np.argmax(np.abs(fn), axis=1) + 3 * (fn[np.arange(len(fn)), np.argmax(np.abs(fn), axis=1)] < 0)
        sub = f[main == k]
        parts.append(Mesh(positions=pos, faces=sub, normals=None, name=f"part{k}"))
    res = bake_normals(parts, low, size=128, extrusion=0.2, max_distance=0.2)
    assert res.report.misses == 0
    inside = res.inside
    assert np.allclose(res.normals[inside], [0, 0, 1], atol=1e-4)  # flat faces: straight up in tangent space



def test_coverage_and_padding():
    tri, bary, inside, overlap = rasterize_uv(np.array([[0.1, 0.1], [0.9, 0.1], [0.1, 0.9]]), np.array([[0, 1, 2]]),
                                              32, 32, dilate=1.0)
    assert inside.sum() > 0 and (tri >= 0).sum() > inside.sum()  # the border ring is covered too
    assert np.allclose(bary[inside].sum(axis=1), 1) and (bary[inside] >= -1e-9).all()
    ring = (tri >= 0) & ~inside
    assert (bary[ring].min(axis=1) < 0).all()  # extrapolated, not clamped
    assert not overlap.any()
    high, low = panel_pair(resolution=64)
    low = low.with_(uvs=[0.25 + 0.5 * low.uvs[0]])
    res = bake_normals(high, compute_tangents(low)[0], size=64, extrusion=0.1, max_distance=0.1, padding=4)
    far = np.zeros((64, 64), bool)
    far[:6, :] = True
    assert np.allclose(res.normals[far], [0, 0, 1])  # beyond the padding: flat
    near = np.zeros((64, 64), bool)
    near[13:15, 16:48] = True  # within 4 texels above the island
    assert not np.allclose(res.normals[near], [0, 0, 1])


def test_overlapping_uvs_are_reported():
    high, _ = panel_pair(resolution=32)
    low, _ = compute_tangents(cube(2.0))  # every face on the whole image
    res = bake_normals(high, low, size=32, extrusion=0.1, max_distance=0.1)
    assert res.report.overlap_share > 0.5 and any("overlapping UVs" in n for n in res.report.notes)


def test_out_of_reach_high_poly_is_reported_never_silent():
    high, low = bumpy_sphere_pair(subdivisions=3)
    far = high.with_(positions=high.positions * 3.0)
    res = bake_normals(far, compute_tangents(low)[0], size=32, extrusion=0.01, max_distance=0.01)
    assert res.report.misses == res.report.texels_covered and res.miss.sum() == res.report.misses
    assert res.report.fallbacks["nearest"] > 0 and any("no high-poly surface" in n for n in res.report.notes)


def test_bad_input():
    high, low = bumpy_sphere_pair(subdivisions=2)
    with pytest.raises(NormalkitError, match="no texture coordinates"):
        bake_normals(high, low.with_(uvs=[]), size=16)
    for size in (0, -4, 100000, 2.5):
        with pytest.raises(NormalkitError, match="size"):
            bake_normals(high, low, size=size)
    with pytest.raises(NormalkitError, match="cage: its topology differs"):
        bake_normals(high, compute_tangents(low)[0], size=16, cage=uv_sphere(5, 9))
    with pytest.raises(NormalkitError, match="samples"):
        bake_normals(high, low, size=16, samples=0)
    with pytest.raises(NormalkitError, match="extrusion"):
        bake_normals(high, low, size=16, extrusion=-1.0)


def test_cage_and_supersampling():
    high, low = bumpy_sphere_pair(subdivisions=5)
    low, _ = compute_tangents(low)
    cage = low.with_(positions=low.positions * 1.1)
    a = bake_normals(high, low, size=128, cage=cage, max_distance=0.2)
    b = bake_normals(high, low, size=128, extrusion=0.1, max_distance=0.2)
    both = a.inside & b.inside
    assert np.median(np.degrees(np.arccos(np.clip(np.sum(a.normals[both] * b.normals[both], -1), -1, 1)))) < 0.5
    c = bake_normals(high, low, size=128, extrusion=0.1, max_distance=0.2, samples=4)
    assert c.report.samples == 4 and np.allclose(np.linalg.norm(c.normals, axis=-1), 1, atol=1e-5)


def test_cli_bake_with_verify_and_report(tmp_path):
    from normalkit.io import write_gltf
    from normalkit.scene import Instance, Scene

    from .test_cli import run

    high, low = bumpy_sphere_pair(subdivisions=5)
    low, _ = compute_tangents(low)
    hp, lp = tmp_path / "high.glb", tmp_path / "low.glb"
    write_gltf(hp, Scene(instances=[Instance(high, np.eye(4))]))
    write_gltf(lp, Scene(instances=[Instance(low, np.eye(4))]))
    out, rep = tmp_path / "n.png", tmp_path / "r.json"
    code, text, err = run("bake", "--high", str(hp), "--low", str(lp), "-o", str(out), "--size", "128",
                          "--extrusion", "0.1", "--max-distance", "0.2", "--report", str(rep), "--verify",
                          "--verify-points", "20000")
    assert code == 0, err
    report = json.loads(rep.read_text())
    for key in ("texels_covered", "misses", "fallbacks", "seconds"):
        assert key in report
    assert report["misses"] == 0 and "rays" in report["seconds"] and report["verify"]["mean_deg"] < 0.5
    assert "verify" in text and "mean" in text
    code, _, err = run("bake", "--high", str(hp), "--low", str(lp), "-o", str(tmp_path / "x.png"), "--size", "0")
    assert code == 2 and "--size" in err and not (tmp_path / "x.png").exists()
    npy = tmp_path / "n.npy"
    assert run("bake", "--high", str(hp), "--low", str(lp), "-o", str(npy), "--size", "32")[0] == 0
    a = np.load(npy)
    assert a.shape == (32, 32, 3) and a.dtype == np.float32


def test_directx_output_negates_green_only(sphere_bake):
    high, low, kw, res = sphere_bake
    dx = bake_normals(high, low, size=64, y="directx", **kw)
    gl = bake_normals(high, low, size=64, **kw)
    assert np.allclose(dx.normals[..., 1], -gl.normals[..., 1])
    assert np.allclose(dx.normals[..., ::2], gl.normals[..., ::2])


def test_cli_bakes_several_high_files_onto_a_low_poly_of_several_primitives(tmp_path):
    """The high-poly in two files (two halves of the bumpy sphere); the low-poly in one file with two
    primitives, one moved by its node: all placed in world space before the bake."""
    from normalkit.io import write_gltf
    from normalkit.mesh import merge
    from normalkit.scene import Instance, Scene

    from .test_cli import run

    high, low = bumpy_sphere_pair(subdivisions=5)
    centre_z = high.positions[high.faces].mean(axis=1)[:, 2]
    halves = [high.with_(faces=high.faces[centre_z >= 0]), high.with_(faces=high.faces[centre_z < 0])]
    for i, part in enumerate(halves):
        write_gltf(tmp_path / f"high{i}.glb", Scene(instances=[Instance(part, np.eye(4))]))
    low, _ = compute_tangents(low)
    top = low.faces[low.positions[low.faces].mean(axis=1)[:, 1] >= 0]
    bottom = low.faces[low.positions[low.faces].mean(axis=1)[:, 1] < 0]
    shifted = low.with_(positions=low.positions + np.float32([0, 0, 5]))
    move_back = np.eye(4)
    move_back[2, 3] = -5.0
    scene = Scene(instances=[Instance(low.with_(faces=top), np.eye(4)), Instance(shifted.with_(faces=bottom),
                                                                                 move_back)])
    write_gltf(tmp_path / "low.glb", scene)
    out = tmp_path / "n.npy"
    code, text, err = run("bake", "--high", str(tmp_path / "high0.glb"), str(tmp_path / "high1.glb"), "--low",
                          str(tmp_path / "low.glb"), "-o", str(out), "--size", "128", "--extrusion", "0.1",
                          "--max-distance", "0.2", "--verify", "--verify-points", "20000")
    assert code == 0, err
    assert "0 misses" in text
    whole = bake_normals(merge(halves), low, size=128, extrusion=0.1, max_distance=0.2)
    a = np.load(out)
    both = whole.inside
    assert np.median(np.abs(a[both] - whole.normals[both])) < 1e-4


@pytest.mark.parametrize("frame", ["mikktspace", "orthonormal"])
def test_bake_transfer_kernel_equals_the_numpy_inverse(frame):
    """bake._kernels.to_tangent_kernel is the fused copy of frame.to_tangent_space: tested equal."""
    from normalkit.bake._kernels import to_tangent_kernel
    from normalkit.frame import to_tangent_space

    rng = np.random.default_rng(1)
    vn, vt, nh = rng.normal(size=(500, 3)), rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    nh /= np.linalg.norm(nh, axis=1, keepdims=True)
    w = np.where(rng.random(500) < 0.5, -1.0, 1.0)
    out = np.empty((500, 3))
    to_tangent_kernel(vn, vt, w, nh, frame == "orthonormal", out)
    assert np.allclose(out, to_tangent_space(vn, vt, w, nh, frame=frame), atol=1e-12)


def test_uvs_in_another_tile_bake_as_a_repeat_sampler_reads_them():
    """UVs moved by whole tiles (DamagedHelmet's lie in v = 1..2) cover the same texels; a triangle across
    u = 1 covers texels at both edges of the map, where REPEAT reads it."""
    _, low = bumpy_sphere_pair()
    here = rasterize_uv(low.uvs[0], low.faces, 128, 128)
    moved = rasterize_uv(low.uvs[0] + np.float32([2, -1]), low.faces, 128, 128)
    same = here[0] == moved[0]  # float32 UVs + 2 lose a few bits: a texel on an edge may change sides
    assert same.mean() > 0.999 and (here[0] >= 0).sum() > 8000
    assert np.abs(here[1][same] - moved[1][same]).max() < 1e-3
    uv = np.array([[0.9, 0.2], [1.1, 0.2], [1.0, 0.6]], np.float32)
    tri, _, inside, _ = rasterize_uv(uv, np.array([[0, 1, 2]]), 64, 64)
    assert inside[:, :4].any() and inside[:, -4:].any() and not inside[:, 16:48].any()
