"""The check behind FBX's corner welding (normalkit.io.fbx._corner_keys), compiled."""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True)
def same_rows(values, index, rep):  # pragma: no cover
    """True when every corner c's values equal those of its group's first corner rep[c] (bit for bit)."""
    for c in range(index.shape[0]):
        a, b = index[c], index[rep[c]]
        if a == b:
            continue
        for k in range(values.shape[1]):
            if values[a, k] != values[b, k]:
                return False
    return True
