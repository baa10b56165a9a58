"""Ray casting against the high-poly (Embree through embreex), with the documented fall-backs."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


class HighPoly:
    """The high-poly surface: a BVH and the normals to read at hits (interpolated vertex normals, or face
    normals for a mesh without them, i.e. flat-shaded)."""

    def __init__(self, positions: NDArray, faces: NDArray, normals: NDArray | None, *, part: NDArray | None = None,
                 names: tuple[str, ...] = ("",), materials: tuple[str, ...] = ("",),
                 material: NDArray | None = None, uvs: list[NDArray] | None = None, colors: NDArray | None = None,
                 looks: tuple[Any, ...] = ()):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        from ..mesh import face_normals

        self.positions = np.ascontiguousarray(positions, np.float32)
        self.faces = np.ascontiguousarray(faces, np.int32)
        self.normals = None if normals is None else np.ascontiguousarray(normals, np.float32)
        self.face_normals = face_normals(self.positions, self.faces)
        self.scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self.scene, self.positions, self.faces)
        self._tree: Any = None  # a scipy cKDTree of triangle centroids, built on first use
        #: per triangle: the part (index into ``names``) and material (index into ``materials``) it belongs to
        self.part = np.zeros(len(self.faces), np.int32) if part is None else np.asarray(part, np.int32)
        self.names = tuple(names)
        self.material = np.zeros(len(self.faces), np.int32) if material is None else np.asarray(material, np.int32)
        self.materials = tuple(materials)
        #: per vertex: UV sets and linear RGBA vertex colours (or None); per material: its Look (or None)
        self.uvs = [np.asarray(u, np.float32) for u in uvs or []]
        self.colors = None if colors is None else np.asarray(colors, np.float32)
        self.looks = tuple(looks)
        span = self.positions.max(axis=0) - self.positions.min(axis=0) if len(self.positions) else np.zeros(3)
        self.scale = float(np.linalg.norm(span.astype(np.float64))) or 1.0  #: the bounding box's diagonal
        self._curvature: NDArray | None = None
        self._occluders: Any = None

    def subset(self, triangles: NDArray) -> HighPoly:
        """The high-poly made of some of its triangles (a bake group), with their parts and materials."""
        used, faces = np.unique(self.faces[triangles], return_inverse=True)
        return HighPoly(self.positions[used], faces.reshape(-1, 3), None if self.normals is None else
                        self.normals[used], part=self.part[triangles], names=self.names,
                        materials=self.materials, material=self.material[triangles],
                        uvs=[u[used] for u in self.uvs], colors=None if self.colors is None else self.colors[used],
                        looks=self.looks)

    def point_at(self, tri: NDArray, bary: NDArray) -> NDArray:
        """Surface points at (triangle, barycentrics), float64."""
        p = self.positions[self.faces[tri]].astype(np.float64)
        return np.einsum("nk,nkc->nc", bary, p)

    @property
    def curvature(self) -> NDArray:
        """Mean curvature per vertex (normalkit.bake.maps.vertex_curvature), computed on first use."""
        if self._curvature is None:
            from .maps import vertex_curvature

            normals = self.normals
            if normals is None:
                from ..mesh import vertex_normals

                normals = vertex_normals(self.positions, self.faces)
            self._curvature = vertex_curvature(self.positions, self.faces, normals)
        return self._curvature

    def occluders(self, low_positions: NDArray, low_faces: NDArray) -> Any:
        """A BVH of the high-poly and the low-poly together (AO with the low-poly as an occluder)."""
        if self._occluders is None:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            scene = rtcore_scene.EmbreeScene()
            TriangleMesh(scene, self.positions, self.faces)
            TriangleMesh(scene, np.ascontiguousarray(low_positions, np.float32),
                         np.ascontiguousarray(low_faces, np.int32))
            self._occluders = scene
        return self._occluders

    def cast(self, origins: NDArray, directions: NDArray, lengths: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Nearest hits: (triangle (n,) int32, -1 on a miss; barycentrics (n, 3); distance (n,))."""
        r = self.scene.run(np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32),
                           dists=np.ascontiguousarray(lengths, np.float32), output=1)
        u, v = r["u"].astype(np.float64), r["v"].astype(np.float64)
        return r["primID"], np.stack([1 - u - v, u, v], -1), r["tfar"].astype(np.float64)

    def normal_at(self, tri: NDArray, bary: NDArray) -> NDArray:
        """Unit high-poly normals at (triangle, barycentrics)."""
        if self.normals is None:
            return self.face_normals[tri].astype(np.float64)
        from ._kernels import normal_at_kernel

        out = np.empty((len(tri), 3))
        normal_at_kernel(self.normals, self.faces, np.asarray(tri, np.int64), np.ascontiguousarray(bary[:, 1]),
                         np.ascontiguousarray(bary[:, 2]), out)
        return out

    def nearest(self, points: NDArray, candidates: int = 16) -> tuple[NDArray, NDArray]:
        """The closest surface point among the triangles with the ``candidates`` nearest centroids:
        (triangle, barycentrics). The last fall-back, for texels no ray reached."""
        from scipy.spatial import cKDTree

        if self._tree is None:
            self._tree = cKDTree(self.positions[self.faces].mean(axis=1))
        k = min(candidates, len(self.faces))
        _, idx = self._tree.query(points, k=k)
        idx = np.asarray(idx).reshape(len(points), k)
        tri = np.empty(len(points), np.int64)
        bary = np.empty((len(points), 3))
        from .._native import closest  # twin: tests/twins/bake_rays.py

        closest(np.ascontiguousarray(points, np.float64), self.positions.astype(np.float64),
                self.faces.astype(np.int64), np.ascontiguousarray(idx, np.int64), tri, bary)
        return tri, bary
