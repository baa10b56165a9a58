"""Per-texel operations on normal maps: flip green, blend a detail map onto a base."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..codec import _check_vectors, renormalize
from ..errors import NormalkitError

BLEND_METHODS = ("rnm", "udn", "whiteout", "linear")


def flip_green(normals: NDArray) -> NDArray:
    """Switch between OpenGL (Y+) and DirectX (Y-) maps: negate Y. Applying it twice is the identity.

    normals : (H, W, 3) float -> (H, W, 3) float32

    Examples
    --------
    >>> import numpy as np
    >>> up = np.array([[[0.0, 0.6, 0.8]]], np.float32)
    >>> flip_green(up).tolist()
    [[[0.0, -0.6000000238418579, 0.800000011920929]]]
    """
    _check_vectors(normals)
    out = np.array(normals, dtype=np.float32)
    out[..., 1] *= -1.0
    return out


def blend(base: NDArray, detail: NDArray, *, method: str = "rnm") -> NDArray:
    """Put a detail normal map on top of a base map (both (H, W, 3) float in [-1, 1], Y+).

    Methods (Barré-Brisebois & Hill, "Blending in Detail", 2012):

    * ``rnm``: reoriented normal mapping, the detail rotated so its up axis follows the base
      (exact for the composition of two height fields' directions; a flat detail returns the base);
    * ``udn``: (b.xy + d.xy, b.z), cheap, flattens strong details;
    * ``whiteout``: (b.xy + d.xy, b.z * d.z);
    * ``linear``: normalize(b + d), the naive average (shown for comparison).

    Returns (H, W, 3) float32 unit vectors.

    Examples
    --------
    A flat detail leaves the base as it was:

    >>> import numpy as np
    >>> base = np.array([[[0.6, 0.0, 0.8]]], np.float32)
    >>> flat = np.array([[[0.0, 0.0, 1.0]]], np.float32)
    >>> np.allclose(blend(base, flat), base)
    True
    """
    _check_vectors(base, "base")
    _check_vectors(detail, "detail")
    if base.shape != detail.shape:
        raise NormalkitError(f"detail: shape {detail.shape} differs from base {base.shape}")
    b = np.asarray(base, np.float32)
    d = np.asarray(detail, np.float32)
    if method == "rnm":
        t = b + np.array([0.0, 0.0, 1.0], np.float32)
        u = d * np.array([-1.0, -1.0, 1.0], np.float32)
        dot = np.einsum("...i,...i->...", t, u)[..., None]
        out = t * dot / np.maximum(t[..., 2:3], 1e-8) - u
    elif method == "udn":
        out = np.concatenate([b[..., :2] + d[..., :2], b[..., 2:]], axis=-1)
    elif method == "whiteout":
        out = np.concatenate([b[..., :2] + d[..., :2], b[..., 2:] * d[..., 2:]], axis=-1)
    elif method == "linear":
        out = b + d
    else:
        raise NormalkitError(f"method: expected one of {', '.join(BLEND_METHODS)}, got {method!r}")
    return renormalize(out)
