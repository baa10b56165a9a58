import numpy as np
import pytest

from normalkit.errors import NormalkitError
from normalkit.mesh import Mesh, brick_wall_geometry, cube, face_normals, plane, torus, uv_sphere, vertex_normals


def test_validation_names_what_is_wrong():
    p = np.zeros((3, 3))
    with pytest.raises(NormalkitError, match="positions"):
        Mesh(positions=np.zeros((3, 2)), faces=[[0, 1, 2]])
    with pytest.raises(NormalkitError, match=r"faces: indices must lie in \[0, 3\)"):
        Mesh(positions=p, faces=[[0, 1, 3]])
    with pytest.raises(NormalkitError, match="NaN or inf"):
        Mesh(positions=np.full((3, 3), np.nan), faces=[[0, 1, 2]])
    with pytest.raises(NormalkitError, match="normals: 2 rows for 3 vertices"):
        Mesh(positions=p, faces=[[0, 1, 2]], normals=np.zeros((2, 3)))
    with pytest.raises(NormalkitError, match="tangents"):
        Mesh(positions=p, faces=[[0, 1, 2]], tangents=np.zeros((3, 3)))


def test_sphere_normals_are_unit_positions_and_faces_point_out():
    m = uv_sphere(16, 32, radius=2.0)
    assert np.allclose(m.positions / 2.0, m.normals, atol=1e-6)
    fn = face_normals(m.positions, m.faces)
    centre = m.positions[m.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", fn, centre) > 0).all()
    assert len(m.faces) == 2 * 16 * 32 - 2 * 32  # pole triangles that would be degenerate are left out
    # computed angle-weighted normals agree with the analytic ones away from the split seam and poles
    # (a seam vertex is duplicated, so each copy only sees the triangles on its side)
    u = m.uvs[0][:, 0]
    inner = (np.abs(m.normals[:, 1]) < 0.95) & (u > 0) & (u < 1)
    err = np.degrees(np.arccos(np.clip(np.sum(vertex_normals(m.positions, m.faces) * m.normals, 1), -1, 1)))
    assert err[inner].max() < 1.0


def test_cube_has_one_uv_island_per_face():
    m = cube(2.0)
    assert m.positions.shape == (24, 3) and m.faces.shape == (12, 3)
    fn = face_normals(m.positions, m.faces)
    assert np.allclose(fn, m.normals[m.faces[:, 0]])  # counter-clockwise, facing out
    for k in range(6):
        uv = m.uvs[0][4 * k:4 * k + 4]
        assert sorted(map(tuple, uv.tolist())) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert np.allclose(np.abs(m.positions), 1.0)


def test_plane_uv_scale_repeats_the_texture():
    m = plane(6.0, 2.0, uv_scale=(3.0, 1.0))
    assert len(m.faces) == 2
    assert m.uvs[0][:, 0].max() == 3.0 and m.uvs[0][:, 1].max() == 1.0
    top = m.positions[:, 1] > 0
    assert np.all(m.uvs[0][top, 1] == 0)  # glTF: v = 0 at the image top


def test_brick_wall_geometry_grows_with_length():
    one = brick_wall_geometry(rows=8, columns=4)
    three = brick_wall_geometry(rows=8, columns=4, repeat=3)
    assert len(three.faces) == 3 * len(one.faces) and len(one.faces) > 100 * 2  # vs 2 for the mapped wall
    assert np.isclose(three.bounds()[1, 0] - three.bounds()[0, 0], 3 * 2.0)


def test_torus_normals_point_away_from_the_tube_centre():
    m = torus(1.0, 0.25, rings=24, sides=12)
    ring = m.positions.copy()
    ring[:, 1] = 0
    ring /= np.linalg.norm(ring, axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(m.positions - ring, axis=1), 0.25, atol=1e-6)
    assert np.allclose((m.positions - ring) / 0.25, m.normals, atol=1e-6)
