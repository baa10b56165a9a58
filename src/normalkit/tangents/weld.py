"""Welding: give equal rows of float attributes one index (hash table, numba).

Equality is float equality, as in mikktspace.c: -0.0 equals +0.0 (both hash the same), NaN is never
passed in (meshes are validated finite).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def _weld_kernel(rows, ids, first):  # pragma: no cover - compiled
    """rows: (n, k) float32 with -0.0 already turned into +0.0 (so equal floats have equal bits)."""
    n, k = rows.shape
    bits_all = rows.view(np.uint32)
    size = 1
    while size < 2 * n + 2:
        size *= 2
    table = np.full(size, -1, np.int64)
    mask = np.uint64(size - 1)
    count = 0
    for i in range(n):
        h = np.uint64(1469598103934665603)
        for j in range(k):
            bits = np.uint64(bits_all[i, j])
            h = (h ^ bits) * np.uint64(1099511628211)
        h ^= h >> np.uint64(29)
        slot = h & mask
        while True:
            r = table[slot]
            if r < 0:
                table[slot] = i
                ids[i] = count
                first[count] = i
                count += 1
                break
            same = True
            for j in range(k):
                if rows[r, j] != rows[i, j]:
                    same = False
                    break
            if same:
                ids[i] = ids[r]
                break
            slot = (slot + np.uint64(1)) & mask
    return count


def weld(rows: NDArray) -> tuple[NDArray, NDArray]:
    """Unique rows of an (n, k) float32 array.

    Returns ``(ids, first)``: ``ids`` (n,) int64 numbers the unique rows in order of first appearance;
    ``first`` (u,) int64 is the first row of each, so ``rows[first][ids]`` equals ``rows``.
    """
    r = np.ascontiguousarray(rows, dtype=np.float32) + np.float32(0.0)  # -0.0 + 0.0 = +0.0
    ids = np.empty(len(r), np.int64)
    first = np.empty(len(r), np.int64)
    count = _weld_kernel(r, ids, first)
    return ids, first[:count].copy()
