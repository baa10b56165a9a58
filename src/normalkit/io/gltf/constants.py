"""glTF's numbers, shared by the checker, the reader and the writer."""

from __future__ import annotations

import numpy as np

#: componentType -> NumPy dtype (and so its size)
COMPONENT_DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
                    5126: np.float32}
COMPONENT_TYPES = set(COMPONENT_DTYPES)
COMPONENT_SIZE = {k: np.dtype(v).itemsize for k, v in COMPONENT_DTYPES.items()}
TYPE_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
INDEX_TYPES = {5121, 5123, 5125}
#: accessors without a bufferView are zeros of their full size: at most this many bytes of them, in all
MAX_ZERO_BYTES = 1 << 28
#: a material's texture references: the glTF slot name of each, as TextureRef.slot keeps it
SLOTS = ("baseColorTexture", "metallicRoughnessTexture", "normalTexture", "occlusionTexture", "emissiveTexture")
#: Material extensions drawn as the specification says; any other one a material uses is named as unsupported.
SUPPORTED_MATERIAL_EXTENSIONS = ("KHR_materials_emissive_strength",)
#: Document-level extensions normalkit reads (textures' KHR_texture_transform included); a file that *requires*
#: another one (extensionsRequired: Draco, meshopt, basisu ...) is refused, since it cannot be read right.
SUPPORTED_EXTENSIONS = ("KHR_lights_punctual", "KHR_texture_transform", "KHR_materials_emissive_strength")
