"""The conventions of normal mapping, stated once and used everywhere.

Inside normalkit a normal map is a float32 array of shape (H, W, 3) with components in [-1, 1]:

* +X points toward +u (image right),
* +Y points toward the top of the image ("Y+": OpenGL, glTF, Blender),
* +Z points out of the surface.

DirectX-style maps ("Y-": Unreal, 3ds Max) differ only in the sign of Y, i.e. ``green' = 1 - green``.
Conversions between the two happen only at the edges (reading, writing, ``--y directx``).

Row 0 of every image array is the *top* of the image. glTF puts UV (0, 0) at the top-left of the image,
so the tangent-space V axis (which points to the image top) is ``1 - v`` of a glTF texture coordinate.
Tangents are vec4: xyz unit length, w = +1 or -1; the bitangent is ``B = w * cross(N, T)``.
"""

from __future__ import annotations

from enum import Enum


class GreenChannel(str, Enum):
    """Which way the green channel of a tangent-space normal map points."""

    OPENGL = "opengl"  #: green up (Y+): OpenGL, glTF, Blender, Unity
    DIRECTX = "directx"  #: green down (Y-): DirectX, Unreal, 3ds Max

    @property
    def y_sign(self) -> float:
        """+1.0 for OpenGL maps, -1.0 for DirectX maps (multiply Y by this to get Y+)."""
        return 1.0 if self is GreenChannel.OPENGL else -1.0


DEFAULT_GREEN = GreenChannel.OPENGL

#: Key under which the green convention is stored in files (PNG tEXt chunk, EXR header attribute).
METADATA_KEY = "normalkit:convention"


def parse_green(value: str | GreenChannel, *, name: str = "y") -> GreenChannel:
    """Return ``value`` as a :class:`GreenChannel`, accepting the usual aliases.

    Raises :class:`~normalkit.errors.NormalkitError` (a ``ValueError``) naming the parameter when the value is
    not a known convention.
    """
    if isinstance(value, GreenChannel):
        return value
    aliases = {
        "opengl": GreenChannel.OPENGL, "gl": GreenChannel.OPENGL, "y+": GreenChannel.OPENGL,
        "directx": GreenChannel.DIRECTX, "dx": GreenChannel.DIRECTX, "y-": GreenChannel.DIRECTX,
    }
    key = str(value).strip().lower()
    if key not in aliases:
        from .errors import NormalkitError

        raise NormalkitError(f"{name}: expected 'opengl' or 'directx', got {value!r}", option=name)
    return aliases[key]


def mikktspace_uv(uv):
    """glTF UVs (n, 2) as MikkTSpace is fed them (docs/conventions.md): (u, 1 - v), V toward the image top.

    glTF's v grows downward from the image top, while the tangent-space V axis (the map's +Y) points up
    the image; MikkTSpace keeps its sign, and that reproduces the TANGENT of glTF sample assets.
    """
    import numpy as np

    out = np.array(uv, dtype=np.float32)
    out[:, 1] = 1.0 - out[:, 1]
    return out
