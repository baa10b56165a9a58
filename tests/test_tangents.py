from pathlib import Path

import numpy as np
import pytest

from normalkit.conventions import mikktspace_uv
from normalkit.errors import NormalkitError
from normalkit.mesh import Mesh, cube, plane, uv_sphere
from normalkit.tangents import compute_tangents, lengyel_tangents, mikktspace_corners, mikktspace_indexed

from .conftest import angle_deg, node_tool

FIXTURES = Path(__file__).parent / "fixtures" / "mikktspace" / "cases.npz"
CASES = sorted({k.split("/")[0] for k in np.load(FIXTURES).files})


def load_case(name):
    d = np.load(FIXTURES)
    return tuple(d[f"{name}/{k}"] for k in ("p", "n", "uv", "sizes", "t"))


@pytest.mark.parametrize("name", CASES)
def test_matches_reference_mikktspace_c(name):
    """Fixtures made by the reference mikktspace.c (tests/fixtures/mikktspace/make_reference.py)."""
    p, n, uv, sizes, ref = load_case(name)
    ours, _ = mikktspace_corners(p, n, uv, sizes)
    assert angle_deg(ours[:, :3], ref[:, :3]).max() <= 0.05
    assert (ours[:, 3] == ref[:, 3]).all()


def test_matches_npm_wasm_build_on_a_fresh_mesh():
    """A second, independent build of the reference (npm ``mikktspace``), on a mesh made here and now."""
    import json
    import os
    import subprocess

    base = node_tool("mikktspace")
    if base is None:
        pytest.skip("node or the npm package mikktspace is missing (make installs it into .venv/npm)")
    rng = np.random.default_rng(11)
    m = uv_sphere(9, 17)
    f = m.faces[rng.permutation(len(m.faces))].reshape(-1)
    p = (m.positions + rng.normal(scale=0.02, size=m.positions.shape))[f].astype(np.float32)
    n = m.normals[f]
    uv = mikktspace_uv(m.uvs[0][f])
    script = ("const {generateTangents}=require('mikktspace');const a=JSON.parse(require('fs').readFileSync(0));"
              "process.stdout.write(JSON.stringify(Array.from(generateTangents(new Float32Array(a.p),"
              "new Float32Array(a.n),new Float32Array(a.uv)))));")
    data = json.dumps({"p": p.ravel().tolist(), "n": n.ravel().tolist(), "uv": uv.ravel().tolist()})
    out = subprocess.run(["node", "-e", script], input=data, capture_output=True, text=True, check=True,
                         env={**os.environ, "NODE_PATH": str(base)}, timeout=120)
    ref = np.array(json.loads(out.stdout), np.float32).reshape(-1, 4)
    ours, _ = mikktspace_corners(p, n, uv)
    assert angle_deg(ours[:, :3], ref[:, :3]).max() <= 0.05 and (ours[:, 3] == ref[:, 3]).all()


def test_reproduces_the_tangents_of_normal_tangent_mirror_test(asset):
    from normalkit.io import load_scene

    m = load_scene(asset("NormalTangentMirrorTest.glb")).instances[0].mesh
    ours, _ = mikktspace_indexed(m.positions, m.normals, mikktspace_uv(m.uvs[0]), m.faces)  # v' = 1 - v
    ref = m.tangents[m.faces.reshape(-1)]
    assert angle_deg(ours[:, :3], ref[:, :3]).max() <= 0.05
    assert (ours[:, 3] == ref[:, 3]).all() and (ref[:, 3] < 0).any()


def test_does_not_depend_on_face_order():
    """Triangles in another order give every corner the same tangent, up to float rounding of sums taken
    in another order (no zero-UV-area triangles here: the reference's one real order dependency)."""
    p, n, uv, sizes, _ = load_case("noisy_torus")
    rng = np.random.default_rng(2)
    perm = rng.permutation(len(sizes))
    corners = (3 * perm[:, None] + np.arange(3)).reshape(-1)
    a, _ = mikktspace_corners(p, n, uv)
    b, _ = mikktspace_corners(p[corners], n[corners], uv[corners])
    assert angle_deg(a[corners, :3], b[:, :3]).max() < 1e-3 and np.array_equal(a[corners, 3], b[:, 3])


def test_indexed_equals_unindexed():
    m = uv_sphere(7, 13)
    uv = mikktspace_uv(m.uvs[0])
    f = m.faces.reshape(-1)
    a, _ = mikktspace_indexed(m.positions, m.normals, uv, m.faces)
    b, _ = mikktspace_corners(m.positions[f], m.normals[f], uv[f])
    assert np.array_equal(a, b)


@pytest.mark.parametrize("method", ["mikktspace", "lengyel"])
def test_plane_tangent_is_plus_x_right_handed(method):
    out, report = compute_tangents(plane(2, 2, segments=(3, 3)), method=method)
    assert np.allclose(out.tangents, [1, 0, 0, 1], atol=1e-6)
    assert report.negative_w_corners == 0


@pytest.mark.parametrize("method", ["mikktspace", "lengyel"])
def test_mirrored_uvs_give_negative_w(method):
    m = plane(2, 1, segments=(4, 2))
    uv = m.uvs[0].copy()
    uv[:, 0] = 1 - uv[:, 0]  # the whole island mirrored in u: tangent -X, handedness -1
    out, _ = compute_tangents(m.with_(uvs=[uv]), method=method)
    assert np.allclose(out.tangents, [-1, 0, 0, -1], atol=1e-6)


@pytest.mark.parametrize("method", ["mikktspace", "lengyel"])
def test_sphere_tangents_follow_u_at_the_equator(method):
    out, _ = compute_tangents(uv_sphere(32, 64), method=method)
    p, t = out.positions, out.tangents
    phi = np.arctan2(-p[:, 2], p[:, 0])
    want = np.stack([-np.sin(phi), np.zeros_like(phi), -np.cos(phi)], -1)  # d/du of (cos, y, -sin)
    u = out.uvs[0][:, 0]
    band = (np.abs(p[:, 1]) < 0.5) & (u > 0) & (u < 1)  # the seam is split: each copy sees one side
    assert angle_deg(t[band, :3], want[band]).max() < 0.5
    # B = w * cross(N, T) points toward the image top: the north pole (+Y)
    b = t[:, 3:4] * np.cross(out.normals, t[:, :3])
    assert (b[band, 1] > 0.5).all()


def test_cube_faces_get_their_own_frames():
    out, _ = compute_tangents(cube())
    assert len(out.positions) == 24  # hard edges and separate islands: nothing welds
    assert np.allclose(np.abs(np.einsum("ij,ij->i", out.tangents[:, :3], out.normals)), 0, atol=1e-6)


def test_lengyel_degenerate_uvs_add_nothing_and_never_nan():
    m = plane(2, 2, segments=(2, 2))
    uv = m.uvs[0].copy()
    uv[:] = 0.5  # no UV area anywhere
    t = lengyel_tangents(m.positions, m.normals, uv, m.faces)
    assert np.isfinite(t).all() and np.allclose(np.linalg.norm(t[:, :3], axis=1), 1)
    assert np.allclose(np.einsum("ij,ij->i", t[:, :3], m.normals), 0, atol=1e-6)


def test_mikktspace_zero_tangents_are_made_unit_and_reported():
    # vertex normals along dP/du: the projected tangent vanishes and the reference returns (0, 0, 0)
    m = plane(2, 2, segments=(1, 1))
    nx = np.tile([1.0, 0.0, 0.0], (4, 1))
    raw, _ = mikktspace_indexed(m.positions, nx, m.uvs[0], m.faces)
    assert np.allclose(raw[:, :3], 0)
    out, report = compute_tangents(m.with_(normals=nx))
    assert report.zero_tangents_replaced == 6
    assert np.allclose(np.linalg.norm(out.tangents[:, :3], axis=1), 1)
    assert np.allclose(np.einsum("ij,ij->i", out.tangents[:, :3], out.normals), 0, atol=1e-6)


def test_no_uv_area_anywhere_gives_the_reference_default():
    m = plane(2, 2, segments=(1, 1))
    t, _ = mikktspace_indexed(m.positions, m.normals, np.full((4, 2), 0.5, np.float32), m.faces)
    assert np.array_equal(t, np.tile(np.float32([1, 0, 0, -1]), (6, 1)))  # as mikktspace.c leaves them


def test_missing_normals_are_computed_and_said():
    out, report = compute_tangents(plane(2, 2, segments=(2, 2)).with_(normals=None))
    assert any("normals were missing" in n for n in report.notes)
    assert np.allclose(out.normals, [0, 0, 1]) and np.allclose(out.tangents, [1, 0, 0, 1], atol=1e-6)


def test_bad_meshes_are_refused():
    with pytest.raises(NormalkitError, match="tangents need texture coordinates"):
        compute_tangents(uv_sphere(4, 8).with_(uvs=[]))
    with pytest.raises(NormalkitError, match="no triangles"):
        compute_tangents(Mesh(positions=np.zeros((3, 3)), faces=np.zeros((0, 3)), uvs=[np.zeros((3, 2))]))
    with pytest.raises(NormalkitError, match="method"):
        compute_tangents(plane(), method="arbitrary")
    with pytest.raises(NormalkitError, match="face_sizes"):
        mikktspace_corners(np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 2)), [5])
