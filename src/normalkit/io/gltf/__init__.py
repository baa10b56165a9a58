"""glTF 2.0 / GLB with pygltflib: ``check`` (every reference, type and count, before anything is used),
``read``, ``write``, ``extensions`` (lights, texture transforms, emissive strength; what is not drawn) and
``constants`` shared by all of them."""

from .check import check_document, texcoord_of, texture_infos
from .extensions import (
           SUPPORTED_EXTENSIONS,
           SUPPORTED_MATERIAL_EXTENSIONS,
           light_def,
           light_matrix,
           unsupported_features,
)
from .read import read_gltf
from .write import write_gltf

__all__ = ["SUPPORTED_EXTENSIONS", "SUPPORTED_MATERIAL_EXTENSIONS", "check_document", "light_def", "light_matrix",
           "read_gltf", "texcoord_of", "texture_infos", "unsupported_features", "write_gltf"]
