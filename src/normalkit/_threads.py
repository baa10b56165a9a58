"""How many threads the kernels called from this thread use: the compiled ones (native/) and those still in
numba, set together (a batch worker's share of its cores, a studio request's share of the machine)."""

from __future__ import annotations

import os
import sys


def use_threads(n: int, *, process: bool = False) -> None:
    """The kernels called from this thread use ``n`` threads (at least 1). numba is not imported for it: with
    ``process`` (a batch worker, whose share of the cores is fixed) a numba loaded later starts with ``n``
    threads; without it (the studio, whose share changes by the request) it keeps its default."""
    n = max(1, int(n))
    from ._native import set_threads

    set_threads(n)
    if "numba" in sys.modules:
        import numba

        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    elif process:
        os.environ["NUMBA_NUM_THREADS"] = str(min(n, os.cpu_count() or n))
