"""Mip chains of normal maps: box-filtered levels, renormalised, with optional Toksvig variance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..codec import _check_vectors, renormalize


@dataclass
class MipLevel:
    normals: NDArray  #: (h, w, 3) float32 unit vectors
    variance: NDArray | None  #: (h, w) float32 Toksvig variance (1 - |avg|) / |avg|, if asked


def mip_chain(normals: NDArray, *, toksvig: bool = False) -> list[MipLevel]:
    """All levels from the full map down to 1x1, each the 2x2 average of the previous, renormalised.

    The average of unit vectors is shorter than one where they disagree; Toksvig (2005) turns that
    shortening into a variance sigma^2 = (1 - |a|) / |a| that a shader adds to the roughness (or
    removes from the specular power) so that mipped bumps do not sparkle. Odd sizes drop the last
    row/column when halving. Level 0 is the input renormalised.
    """
    _check_vectors(normals)
    cur = np.asarray(normals, np.float32)
    levels = [MipLevel(renormalize(cur), np.zeros(cur.shape[:2], np.float32) if toksvig else None)]
    avg = cur
    while max(avg.shape[:2]) > 1:
        h, w = avg.shape[:2]
        a = avg[: h - h % 2 if h > 1 else 1, : w - w % 2 if w > 1 else 1]
        if a.shape[0] > 1:
            a = 0.5 * (a[0::2] + a[1::2])
        if a.shape[1] > 1:
            a = 0.5 * (a[:, 0::2] + a[:, 1::2])
        # average the *unit* vectors of the finer level, as a GPU would average texels
        length = np.linalg.norm(a, axis=-1)
        var = ((1.0 - length) / np.maximum(length, 1e-6)).astype(np.float32) if toksvig else None
        levels.append(MipLevel(renormalize(a), var))
        avg = levels[-1].normals
    return levels
