"""Compile and cache every numba kernel once, on tiny inputs (``normalkit compile``; ``make`` runs it).

numba compiles a kernel the first time it is called with a new type signature and keeps the machine code
in its cache (``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``). Without this step the first
``generate`` takes about 10 s and the first ``tangents`` about 20 s longer than later runs.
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

    # normals from height, quantisation, renormalisation, BC5, the radix select, generate's AO, welding and
    # Lengyel's tangents are compiled with the package (native/): nothing to do for them here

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
