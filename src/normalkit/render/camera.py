"""Cameras as plain NumPy (column vectors, OpenGL clip space): testable without GL."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import NormalkitError


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> NDArray:
    """View matrix (4, 4): world to camera space, the camera looking down its -Z."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    f = target - eye
    if np.linalg.norm(f) == 0:
        raise NormalkitError("camera: eye and target are the same point")
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking along up: pick another up
        s = np.cross(f, (0.0, 0.0, 1.0) if abs(f[1]) > 0.9 else (0.0, 1.0, 0.0))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> NDArray:
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(half_height: float, aspect: float, near: float, far: float) -> NDArray:
    m = np.eye(4)
    m[0, 0], m[1, 1] = 1.0 / (half_height * aspect), 1.0 / half_height
    m[2, 2], m[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return m


@dataclass
class Camera:
    """A look-at camera; ``ortho`` (half height in world units) switches to orthographic."""

    eye: tuple[float, float, float] = (0.0, 0.0, 4.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov: float = 40.0
    ortho: float | None = None
    near: float | None = None
    far: float | None = None

    def matrices(self, aspect: float) -> tuple[NDArray, NDArray]:
        """(view, projection)."""
        dist = float(np.linalg.norm(np.subtract(self.eye, self.target)))
        near = self.near if self.near is not None else max(dist * 0.01, 1e-4)
        far = self.far if self.far is not None else dist * 10 + 10
        view = look_at(self.eye, self.target, self.up)
        if self.ortho is not None:
            return view, orthographic(self.ortho, aspect, near, far)
        return view, perspective(self.fov, aspect, near, far)


def orbit(target, distance: float, azimuth_deg: float, elevation_deg: float, **kw) -> Camera:
    """A camera on a sphere around ``target``: azimuth about +Y from +Z, elevation above the XZ plane."""
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    offset = distance * np.array([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)])
    return Camera(eye=tuple(np.asarray(target, float) + offset), target=tuple(target), **kw)


def frame_bounds(lo: NDArray, hi: NDArray, *, fov: float = 40.0, azimuth: float = 0.0,
                 elevation: float = 0.0) -> Camera:
    """A camera that sees the whole box from the given direction."""
    centre = (np.asarray(lo) + np.asarray(hi)) / 2
    radius = max(float(np.linalg.norm(np.asarray(hi) - np.asarray(lo)) / 2), 1e-6)
    dist = radius / np.sin(np.radians(fov) / 2) * 1.05
    return orbit(centre, dist, azimuth, elevation, fov=fov)
