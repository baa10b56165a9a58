"""Normal maps from images: height from colour, normals from height (array in, array out)."""

from .height import dequantize_height, height_from_image
from .normals import (
    DETAIL_PRESETS,
    KERNELS,
    band_sigma,
    normals_from_gradient,
    normals_from_height,
    preload,
)
from .options import DEFAULTS, EDGES, MAX_BANDS, SOURCES, GenerateOptions

__all__ = ["DEFAULTS", "DETAIL_PRESETS", "EDGES", "KERNELS", "MAX_BANDS", "SOURCES", "GenerateOptions",
           "band_sigma", "dequantize_height", "height_from_image", "normals_from_gradient", "normals_from_height",
           "preload"]
