"""normalkit: tangent-space normal mapping, from images and meshes to pixels.

The public API is curated here and imported lazily, so ``import normalkit`` stays cheap::

    import normalkit as nk
    n = nk.normals_from_height(height, strength=4.0, kernel="sobel", edges="wrap")
    nk.write_normal_map("rocks_n.png", n)
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_API = {
    "GreenChannel": "conventions", "parse_green": "conventions", "NormalkitError": "errors",
    "encode": "codec", "decode": "codec", "renormalize": "codec", "reconstruct_z": "codec",
    "height_from_image": "generate", "normals_from_height": "generate", "normals_from_gradient": "generate",
    "flip_green": "maps", "blend": "maps", "height_from_normals": "maps", "mip_chain": "maps",
    "check_map": "maps", "detect_convention": "maps",
    "read_image": "io", "write_image": "io", "read_normal_map": "io", "write_normal_map": "io",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module 'normalkit' has no attribute {name!r}")
