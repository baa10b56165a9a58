"""Compile and cache the kernels still in numba (MikkTSpace) once, on tiny inputs (``normalkit compile``; ``make``
runs it). The others are compiled when the package is built (native/).

numba compiles a kernel the first time it is called with a new type signature and keeps the machine code
in its cache (``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``). Without this step the first
``tangents`` takes about 20 s longer than later runs.
"""

from __future__ import annotations

import time
from typing import IO


def warm_up(log: IO[str] | None = None) -> float:
    """Call each kernel with the signatures the commands use; returns the seconds it took."""
    t0 = time.perf_counter()

    def say(what: str) -> None:
        if log is not None:
            print(f"[{time.perf_counter() - t0:5.1f}s] compiling {what}", file=log, flush=True)

    # every other kernel (normals from height, quantisation, BC5, generate's AO, welding, Lengyel's tangents, the
    # baker's) is compiled with the package (native/): only MikkTSpace is left to numba
    from .mesh import uv_sphere
    from .tangents import compute_tangents

    say("tangents")
    compute_tangents(uv_sphere(6, 8), method="mikktspace")
    return time.perf_counter() - t0
