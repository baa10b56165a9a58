"""Twin of native/kernels.cpp's over_background (was normalkit.render.draw's NumPy expression)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def over_background(premultiplied: NDArray, background: Any) -> NDArray:
    """The frame as written: the renderer draws premultiplied over nothing (edges and BLEND surfaces hold colour
    x coverage); with no ``background`` the colour is un-premultiplied to the straight alpha PNG means, else it
    is composited over the colour (in the frame's own encoding, as the GPU blends) with alpha 1.
    uint8 (sRGB) or float32 (linear) RGBA; a new array."""
    a = premultiplied
    integer = a.dtype == np.uint8
    top = np.float32(255.0 if integer else 1.0)
    rgb = a[..., :3].astype(np.float32)
    alpha = a[..., 3:].astype(np.float32)
    if background is None:
        out = np.where(alpha > 0, rgb * top / np.maximum(alpha, np.float32(1e-30)), np.float32(0.0))
        new_alpha = alpha
    else:
        out = rgb + np.asarray(background, np.float32) * top * (np.float32(1.0) - alpha / top)
        new_alpha = np.full_like(alpha, top)
    result = np.concatenate([out, new_alpha], axis=-1)
    if integer:
        return np.clip(np.floor(result + np.float32(0.5)), 0, 255).astype(np.uint8)
    return result.astype(np.float32)
