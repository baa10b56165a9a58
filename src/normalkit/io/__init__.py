"""Files: images and normal maps (``images``), meshes and scenes (``meshes``, ``gltf``).

The only package in normalkit that opens files. Mesh readers are imported on first use (they need
the ``mesh`` extra).
"""

from .images import (
    COMPRESSED_SUFFIXES,
    FLOAT_SUFFIXES,
    READ_SUFFIXES,
    WRITE_SUFFIXES,
    Image,
    convention_meta,
    decode_image_bytes,
    read_image,
    read_normal_map,
    write_image,
    write_normal_map,
)


def load_scene(path):  # noqa: ANN001 - thin lazy wrapper, documented in .meshes
    from .meshes import load_scene as _load

    return _load(path)


def write_gltf(path, scene, *, overwrite: bool = False):  # noqa: ANN001
    from .gltf import write_gltf as _write

    return _write(path, scene, overwrite=overwrite)


__all__ = [
    "load_scene", "write_gltf",
    "COMPRESSED_SUFFIXES", "FLOAT_SUFFIXES", "READ_SUFFIXES", "WRITE_SUFFIXES", "Image", "convention_meta",
    "decode_image_bytes", "read_image", "read_normal_map", "write_image", "write_normal_map",
]
