"""normalkit: tangent-space normal mapping, from images and meshes to pixels.

The public API is curated here and imported lazily, so ``import normalkit`` stays cheap::

    import normalkit as nk
    n = nk.normals_from_height(height, strength=4.0, kernel="sobel", edges="wrap")
    nk.write_normal_map("rocks_n.png", n)

Arrays in, arrays out at this level; :mod:`normalkit.ops` has the operations the command line runs (files in,
files out, one options dataclass each: ``nk.ops.generate(src, dst, nk.GenerateOptions(strength=12))``).
docs/api.md lists everything here with its documentation.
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
    "load_scene": "io", "write_gltf": "io",
    "Mesh": "mesh", "compute_tangents": "tangents",
    "bake_normals": "bake", "verify_bake": "bake",
    "Renderer": "render", "RenderSettings": "render", "Camera": "render",
    "GenerateOptions": "generate",
}
#: subpackages offered as attributes (imported when first used)
_MODULES = ("ops", "options")

__all__ = ["__version__", *_API, *_MODULES]


def __getattr__(name: str) -> Any:
    if name in _API:
        return getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    if name in _MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'normalkit' has no attribute {name!r}")


def __dir__() -> list[str]:  # completion and help() see the lazy names too
    return sorted(set(globals()) | set(__all__))
