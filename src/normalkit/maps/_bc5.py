"""BC5 blocks for normal maps: two BC4 channels (X, Y), chosen for the angle a shader sees.

Each 4x4 block stores, per channel, two endpoints e0 > e1 (8-bit) and a 3-bit index per texel into the palette
``e0, e1, (6 e0 + e1) // 7, ..., (e0 + 6 e1) // 7`` (integer division, as texture2ddecoder decodes it: tested in
tests/test_compress.py; the D3D rule's exact interpolation differs by under one step). The targets are the float
map's x and y, not their 8-bit rounding, so no half step is lost before the block is made.

Per channel (``quality``):

- fast: endpoints at the block's extremes, then one least-squares refit of both endpoints to the indices chosen;
- normal: refits until they stop improving; where the block spans more than 7 steps, insets of the extremes
  (outliers cost less than a palette spread over them), a refit and ``WALK`` moves to the best pair within one
  step; then the joint pass. It matches the exhaustive per-channel search's mean on a noisy map (the test);
- best: every pair within ``2 + range / 8`` steps of the extremes, then a longer joint pass.

The joint pass (both channels spanning more than 7 steps) re-chooses each channel's endpoints given the other's
decoded error, ``JOINT_WALK`` moves: a texel's angle is about ``sqrt(dx² + dy²)`` (flat normals; the tilt weights
are near 1 where BC5's error is large), so the cost per texel is ``(dx² + dy²)^(3/4)``: between the squared error
a BC4 encoder minimises alone (which keeps the p99 down) and the mean angle itself (which alone trades p99 for
the mean). Indices are the nearest palette entries whatever the cost, which grows with the distance.

The search runs in the compiled kernels (native/kernels.cpp, ``encode_bc5``); its specification, loop for loop, is
the numba twin in tests/twins/bc5.py, and tests/test_native.py compares their bytes and angles. Every loop is over
integers, float64 and float32 in a fixed order, without fast-math or FMA: the same bytes on every CPU.
"""

from __future__ import annotations

import numpy as np

QUALITY = {"fast": 0, "normal": 1, "best": 2}


def encode_bc5(normals: np.ndarray, quality: str = "normal", *, directx: bool = False,
               measure: bool = False) -> tuple[bytes, np.ndarray | None]:
    """(H, W, 3) unit vectors (Y+): the BC5 blocks of their x and y (the green stored as ``directx`` says) and,
    with ``measure``, each texel's angular error in degrees as a shader sees the blocks."""
    from .._native import encode_bc5 as bc5_kernel

    n = np.ascontiguousarray(normals, np.float32)
    out = np.empty(((n.shape[0] + 3) // 4) * ((n.shape[1] + 3) // 4) * 16, np.uint8)
    angles = np.empty(n.shape[:2] if measure else (0, 0), np.float32)
    bc5_kernel(n, bool(directx), QUALITY[quality], out, angles)
    return out.tobytes(), angles if measure else None
