"""Baking high-poly detail into low-poly normal maps (Embree ray casting; the renderer's frame rule inverted)."""

from .core import SPACES, BakeReport, BakeResult, MapSettings, bake_normals, merge_high
from .raster import rasterize_uv
from .verify import VerifyReport, bilinear, verify_bake

__all__ = ["SPACES", "BakeReport", "BakeResult", "MapSettings", "VerifyReport", "bake_normals", "bilinear",
           "merge_high", "rasterize_uv", "verify_bake"]
