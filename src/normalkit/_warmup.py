"""Compile and cache every numba kernel once, on tiny inputs (``normalkit compile``; ``make`` runs it).

numba compiles a kernel the first time it is called with a new type signature and keeps the machine code
in its cache (``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``). Without this step the first
``generate`` takes about 10 s and the first ``tangents`` about 20 s longer than later runs.
"""

from __future__ import annotations

import time
from typing import IO

import numpy as np


def warm_up(log: IO[str] | None = None) -> float:
    """Call each kernel with the signatures the commands use; returns the seconds it took."""
    t0 = time.perf_counter()

    def say(what: str) -> None:
        if log is not None:
            print(f"[{time.perf_counter() - t0:5.1f}s] compiling {what}", file=log, flush=True)

    from .codec import encode
    from .generate import normals_from_height

    say("generate")
    for dtype in (np.uint8, np.uint16, np.float32):
        for bits in (None, 8, 16):
            normals_from_height(np.zeros((8, 8), dtype), bits=bits)
    normals_from_height(np.zeros((8, 8), np.float32), scales="fine")
    normals_from_height(np.zeros((8, 8), np.uint8), bits=8, dither=True)
    encode(np.zeros((2, 2, 3), np.float32), bits=8)
    from ._quantize import renormalize_kernel
    from .generate.surface import ambient_occlusion
    from .maps._bc5 import encode_bc5

    v = np.ones((4, 4, 3), np.float32)
    renormalize_kernel(v, np.empty_like(v))
    encode_bc5(v / np.sqrt(np.float32(3)), measure=True)
    from .maps.compress import kth_smallest

    kth_smallest(np.zeros(1 << 16, np.float32), 0)  # the p99 of large maps' reports

    ambient_occlusion(np.zeros((4, 4), np.float32), strength=1.0, radius=2, directions=4)
    encode(np.zeros((2, 2, 3), np.float32), bits=16)

    from .mesh import uv_sphere
    from .tangents import compute_tangents

    say("tangents")
    sphere = uv_sphere(6, 8)
    compute_tangents(sphere, method="mikktspace")
    compute_tangents(sphere, method="lengyel")
    try:
        import embreex  # noqa: F401
    except ImportError:  # the bake extra is not installed
        return time.perf_counter() - t0
    from .bake import bake_normals

    say("bake")
    bake_normals(sphere, sphere, size=8, padding=1)
    return time.perf_counter() - t0
