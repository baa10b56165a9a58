"""Twin of native/kernels.cpp's weld (was normalkit.tangents.weld's numba kernel)."""

from __future__ import annotations

import numba
import numpy as np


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
