"""Normal maps from images: height from colour, normals from height (array in, array out)."""

from .height import SOURCES, dequantize_height, height_from_image
from .normals import (
    DETAIL_PRESETS,
    EDGES,
    KERNELS,
    band_sigma,
    normals_from_gradient,
    normals_from_height,
    preload,
)
from .options import DEFAULTS, MAX_BANDS, GenerateOptions

__all__ = ["DEFAULTS", "DETAIL_PRESETS", "EDGES", "KERNELS", "MAX_BANDS", "SOURCES", "GenerateOptions",
           "band_sigma", "dequantize_height", "height_from_image", "normals_from_gradient", "normals_from_height",
           "preload"]
