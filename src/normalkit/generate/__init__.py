"""Normal maps from images: height from colour, normals from height (array in, array out).

Names are imported when first used, so reading the options (``normalkit.generate.options``, what the command
line's parser needs) does not load NumPy and the kernels."""

from __future__ import annotations

from .._lazy import lazy
from .options import DEFAULTS, DETAIL_PRESETS, EDGES, MAX_BANDS, SOURCES, GenerateOptions

_LAZY = {"dequantize_height": "height", "height_from_image": "height", "KERNELS": "normals", "band_sigma": "normals",
         "normals_from_gradient": "normals", "normals_from_height": "normals", "preload": "normals"}

__all__ = ["DEFAULTS", "DETAIL_PRESETS", "EDGES", "KERNELS", "MAX_BANDS", "SOURCES", "GenerateOptions",
           "band_sigma", "dequantize_height", "height_from_image", "normals_from_gradient", "normals_from_height",
           "preload"]


__getattr__, __dir__ = lazy(__name__, _LAZY, __all__)
