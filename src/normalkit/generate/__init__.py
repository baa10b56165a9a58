"""Normal maps from images: height from colour, normals from height (array in, array out).

Names are imported when first used, so reading the options (``normalkit.generate.options``, what the command
line's parser needs) does not load NumPy and the kernels."""

from __future__ import annotations

import importlib
from typing import Any

from .options import DEFAULTS, DETAIL_PRESETS, EDGES, MAX_BANDS, SOURCES, GenerateOptions

_LAZY = {"dequantize_height": "height", "height_from_image": "height", "KERNELS": "normals", "band_sigma": "normals",
         "normals_from_gradient": "normals", "normals_from_height": "normals", "preload": "normals"}

__all__ = ["DEFAULTS", "DETAIL_PRESETS", "EDGES", "KERNELS", "MAX_BANDS", "SOURCES", "GenerateOptions",
           "band_sigma", "dequantize_height", "height_from_image", "normals_from_gradient", "normals_from_height",
           "preload"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
