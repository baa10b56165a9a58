"""
normalkit's compiled kernels (native/kernels.cpp; regenerate this stub: python -m nanobind.stubgen -m normalkit._native -o src/normalkit/_native.pyi)
"""

from typing import Annotated

import numpy
from numpy.typing import NDArray


def normals(height: Annotated[NDArray, dict(shape=(None, None), order='C', device='cpu')], scale: float, wrap: bool, derivative: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu', writable=False)], smoothing: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu', writable=False)], strength: float, flip: int, min_z: float, maxv: float, seed: int, blocks: int, out: Annotated[NDArray, dict(shape=(None, None, None), order='C', device='cpu')]) -> None:
    """Normals from height into out (float32, or quantised uint8/uint16)"""

def gradient(height: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], scale: float, wrap: bool, derivative: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu', writable=False)], smoothing: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu', writable=False)], weight: float, blocks: int, acc: Annotated[NDArray[numpy.float32], dict(shape=(None, None, None), order='C', device='cpu')]) -> None:
    """acc[..., 0] += weight * dh/dx, acc[..., 1] += weight * dh/drow"""

def encode(vectors: Annotated[NDArray[numpy.float32], dict(shape=(None, None, None), order='C', device='cpu', writable=False)], maxv: float, seed: int, flip: int, out: Annotated[NDArray, dict(shape=(None, None, None), order='C')]) -> None:
    """Quantise (H, W, C) float32 vectors into uint8/uint16 out"""

def renormalize(vectors: Annotated[NDArray[numpy.float32], dict(shape=(None, None, None), order='C', device='cpu', writable=False)], out: Annotated[NDArray[numpy.float32], dict(shape=(None, None, None), order='C', device='cpu')]) -> None:
    """out = n / |n| per vector, (0, 0, 1) for zero vectors"""

def encode_bc5(vectors: Annotated[NDArray[numpy.float32], dict(shape=(None, None, None), order='C', device='cpu', writable=False)], flip: bool, quality: int, out: Annotated[NDArray[numpy.uint8], dict(shape=(None,), order='C', device='cpu')], angles: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')]) -> None:
    """BC5 blocks of (H, W, 3) vectors into out; angles (H, W) or (0, 0)"""

def bits_histogram(bits: Annotated[NDArray[numpy.uint32], dict(shape=(None,), order='C', device='cpu', writable=False)], high: int, counts: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu')]) -> None:
    """Counts of float32 bit patterns in IEEE order (the radix select)"""

def over_background(frame: Annotated[NDArray, dict(shape=(None, None, None), order='C', device='cpu')], background: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu', writable=False)], out: Annotated[NDArray, dict(shape=(None, None, None), order='C', device='cpu')]) -> None:
    """Premultiplied RGBA to straight alpha, or over a background colour"""

def weld(rows: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], ids: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu')], first: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu')]) -> int:
    """
    Unique rows of (n, k) float32 (-0.0 made +0.0): ids by first appearance, the first row of each; the count
    """

def lengyel(positions: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], normals: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], uvs: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], faces: Annotated[NDArray[numpy.int64], dict(shape=(None, None), order='C', device='cpu', writable=False)], out: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')]) -> None:
    """Lengyel's per-vertex tangents (n, 4) of an indexed triangle mesh"""

def ambient_occlusion(height: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], cos_d: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], sin_d: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], radius: int, wrap: bool, out: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')]) -> None:
    """Horizon-based AO of a height field (float64), per texel"""

def bake_surface(arg0: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.int32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg4: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg5: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg6: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg7: float, arg8: float, arg9: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], arg10: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], arg11: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], arg12: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')], arg13: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], arg14: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], arg15: Annotated[NDArray[numpy.float32], dict(shape=(None,), order='C', device='cpu')], /) -> None:
    """
    The low-poly interpolated as the vertex stage does, and each sample's ray
    """

def bake_normal_at(arg0: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.int32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg4: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg5: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """Unit interpolated high-poly normals at hits (misses skipped)"""

def bake_to_tangent(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg4: bool, arg5: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """m = [T B N]^-1 n_high by Cramer's rule, normalised"""

def bake_normalize(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.bool_], dict(shape=(None,), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """out = acc / |acc| where covered and |acc| > 0"""

def bake_hit_values(arg0: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.int32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg4: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg5: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg6: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg7: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')], arg8: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')], /) -> None:
    """Height along the ray axis and interpolated curvature at hits"""

def bake_scatter_add(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], arg1: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], /) -> None:
    """acc[idx] += values (no repeated index within a call)"""

def bake_mean(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.bool_], dict(shape=(None,), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """out = acc / count where covered"""

def rasterize(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.int64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: int, arg3: int, arg4: float, arg5: float, arg6: float, arg7: Annotated[NDArray[numpy.int32], dict(shape=(None, None), order='C', device='cpu')], arg8: Annotated[NDArray[numpy.float64], dict(shape=(None, None, None), order='C', device='cpu')], arg9: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], arg10: Annotated[NDArray[numpy.int32], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """
    Triangles in UV space: triangle, barycentrics, distance, coverage count per texel
    """

def closest(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.int64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.int64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg4: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu')], arg5: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """
    The closest point among candidate triangles: (triangle, barycentrics) per point
    """

def hemisphere(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg4: int, arg5: float, arg6: float, arg7: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], arg8: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """Cosine-weighted rays about each normal (stratified, seeded per sample)"""

def occlusion(arg0: Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg3: int, arg4: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')], arg5: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """The unoccluded share of each sample's rays and their mean direction"""

def distance(arg0: Annotated[NDArray[numpy.int32], dict(shape=(None,), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg2: int, arg3: float, arg4: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')], /) -> None:
    """The mean of min(distance, cap) over each sample's rays, over cap"""

def curvature_sums(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.int64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu')], /) -> None:
    """Per vertex, the normal equations of the shape operator's fit"""

def curvature_solve(arg0: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu')], /) -> None:
    """Mean curvature per vertex from the two halves' sums"""

def mikktspace(arg0: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg1: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg2: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu', writable=False)], arg3: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg4: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg5: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg6: float, arg7: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg8: Annotated[NDArray[numpy.int64], dict(shape=(None,), order='C', device='cpu', writable=False)], arg9: Annotated[NDArray[numpy.float32], dict(shape=(None, None), order='C', device='cpu')], arg10: Annotated[NDArray[numpy.bool_], dict(shape=(None,), order='C', device='cpu')], /) -> int:
    """
    MikkTSpace tangent and orientation of every face corner; the degenerate count
    """

def threads() -> int:
    """
    Threads a kernel uses (set_threads, else NORMALKIT_THREADS, else the CPU count)
    """

def set_threads(n: int) -> None:
    """
    Threads the kernels called from this thread use from now on (0: NORMALKIT_THREADS or the CPU count)
    """
