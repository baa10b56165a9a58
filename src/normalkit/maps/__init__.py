"""Tools for existing normal maps: flip, blend, integrate to height, mip chains and checks."""

from ..codec import reconstruct_z, renormalize
from .check import MapReport, check_map, detect_convention, seam_ratio
from .integrate import HeightResult, gradient_from_normals, height_from_normals, normalize_height
from .mips import MipLevel, mip_chain
from .ops import BLEND_METHODS, blend, flip_green

__all__ = ["BLEND_METHODS", "HeightResult", "MapReport", "MipLevel", "blend", "check_map",
           "detect_convention", "flip_green", "gradient_from_normals", "height_from_normals", "mip_chain",
           "normalize_height", "reconstruct_z", "renormalize", "seam_ratio"]
