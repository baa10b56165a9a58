"""Does an image tile? One rule for every command: ``generate`` notes an input that does not, ``check`` reports
it of a map (docs/conventions.md)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Above this seam ratio an image is said not to tile
NOT_TILING = 3.0


def seam_ratio(image: NDArray) -> float:
    """Mean |difference| across the wrap seams over the mean |difference| of neighbouring texels (1: tiles), over
    the first three channels summed. The one rule for "does it tile": ``generate`` applies it to the image it reads
    and ``check`` to the map's texels as stored, so one file gets one answer from both (the ratio does not change
    under the per-channel scale of decoding). Only the edges and every step-th row and column are read (and
    converted): a 16384² upload costs a few MB here, not a float copy of the image."""
    a = np.asarray(image)
    if a.ndim not in (2, 3) or min(a.shape[:2]) < 3:
        return 1.0

    def values(x: NDArray) -> NDArray:
        x = np.asarray(x, np.float64)
        return x[..., :3] if a.ndim == 3 else x[..., None]

    def mean_abs(d: NDArray) -> float:
        return float(np.abs(d).sum(axis=-1).mean())

    rows, cols = a.shape[:2]
    seam = (mean_abs(values(a[:, 0]) - values(a[:, -1])) * rows
            + mean_abs(values(a[0]) - values(a[-1])) * cols) / (rows + cols)
    step = max(1, min(rows, cols) // 256)  # neighbours on every step-th row and column: the same mean, cheaper
    inner = (mean_abs(np.diff(values(a[::step]), axis=1)) + mean_abs(np.diff(values(a[:, ::step]), axis=0))) / 2
    if inner <= 1e-12:
        return 1.0 if seam <= 1e-12 else float("inf")
    return float(seam / inner)
