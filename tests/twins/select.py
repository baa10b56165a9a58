"""Twin of native/kernels.cpp's radix-select histogram (was normalkit.maps._select; numba)."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def bits_histogram(bits, high, counts):  # pragma: no cover - compiled
    """Counts of float32 bit patterns in IEEE order (compress.kth_smallest's radix select): with high < 0, of
    each pattern's 16 high bits; else of the 16 low bits of the patterns whose high bits are ``high``."""
    for i in range(bits.shape[0]):
        u = np.uint32(bits[i])
        key = ~u if u >> np.uint32(31) else u | np.uint32(0x80000000)
        top = np.int64(key >> np.uint32(16))
        if high < 0:
            counts[top] += 1
        elif top == high:
            counts[np.int64(key & np.uint32(0xFFFF))] += 1
