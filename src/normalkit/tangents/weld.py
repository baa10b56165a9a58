"""Welding: give equal rows of float attributes one index (a hash table, compiled: native/kernels.cpp; its twin
is tests/twins/weld.py).

Equality is float equality, as in mikktspace.c: -0.0 equals +0.0 (both hash the same), NaN is never
passed in (meshes are validated finite).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def weld(rows: NDArray) -> tuple[NDArray, NDArray]:
    """Unique rows of an (n, k) float32 array.

    Returns ``(ids, first)``: ``ids`` (n,) int64 numbers the unique rows in order of first appearance;
    ``first`` (u,) int64 is the first row of each, so ``rows[first][ids]`` equals ``rows``.
    """
    r = np.ascontiguousarray(rows, dtype=np.float32) + np.float32(0.0)  # -0.0 + 0.0 = +0.0
    ids = np.empty(len(r), np.int64)
    first = np.empty(len(r), np.int64)
    from .._native import weld as weld_kernel

    count = weld_kernel(r, ids, first)
    return ids, first[:count].copy()
