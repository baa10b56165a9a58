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
    """All levels from the full map down to 1x1: each texel the mean of the level-0 unit vectors under it.

    The mean is accumulated as a moment (the 2x2 average of the previous level's *unnormalised* mean), so every
    level's texel is the box average of its whole full-resolution footprint; its direction, renormalised, is the
    level's normal. The mean of unit vectors is shorter than one where they disagree; Toksvig (2005) turns that
    shortening into a variance sigma^2 = (1 - |a|) / |a| that a shader adds to the roughness (or removes from
    the specular power) so that mipped bumps do not sparkle. Because the moment covers the whole footprint, the
    coarse levels report the variance of all the detail below them (the 1x1 level: of the whole map). Odd sizes
    drop the last row/column when halving. Level 0 is the input renormalised, variance 0.
    """
    _check_vectors(normals)
    unit = renormalize(np.asarray(normals, np.float32))
    levels = [MipLevel(unit, np.zeros(unit.shape[:2], np.float32) if toksvig else None)]
    # Sums in float64 where the variance is wanted (1 - |mean| is tiny where the map is flat), else float32:
    # the normals' directions do not need more. No float64 copy of the full map either way.
    acc = np.float64 if toksvig else np.float32
    moment = unit
    while max(moment.shape[:2]) > 1:
        h, w = moment.shape[:2]
        a = moment[: h - h % 2 if h > 1 else 1, : w - w % 2 if w > 1 else 1]
        if a.shape[0] > 1:
            a = np.add(a[0::2], a[1::2], dtype=acc) * acc(0.5)
        if a.shape[1] > 1:
            a = np.add(a[:, 0::2], a[:, 1::2], dtype=acc) * acc(0.5)
        a = np.asarray(a, acc)
        moment = a
        length = np.sqrt(a[..., 0] * a[..., 0] + a[..., 1] * a[..., 1] + a[..., 2] * a[..., 2])
        var = ((1.0 - length) / np.maximum(length, 1e-6)).astype(np.float32) if toksvig else None
        levels.append(MipLevel(renormalize(moment.astype(np.float32)), var))
    return levels
