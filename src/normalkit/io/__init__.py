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
    NormalRows,
    convention_meta,
    decode_image_bytes,
    read_image,
    read_normal_map,
    read_normal_rows,
    write_image,
    write_normal_map,
)


def load_scene(path):  # noqa: ANN001 - thin lazy wrapper of .meshes.load_scene
    """Read a .gltf/.glb/.obj/.ply file into a :class:`~normalkit.scene.Scene`: instances (a mesh in its own
    space and its world matrix), materials, images and lights. Bad files are refused with one line naming the
    file and the field (docs/hardening.md)."""
    from .meshes import load_scene as _load

    return _load(path)


def write_gltf(path, scene, *, overwrite: bool = False):  # noqa: ANN001
    """Write a scene as .gltf or .glb (by the suffix), atomically; a scene read from glTF keeps its document
    (nodes, materials, animations...), its vertex data replaced by the scene's meshes, TANGENT included."""
    from .gltf import write_gltf as _write

    return _write(path, scene, overwrite=overwrite)


__all__ = [
    "load_scene", "write_gltf",
    "COMPRESSED_SUFFIXES", "FLOAT_SUFFIXES", "READ_SUFFIXES", "WRITE_SUFFIXES", "Image", "convention_meta",
    "NormalRows", "decode_image_bytes", "read_image", "read_normal_map", "read_normal_rows", "write_image",
    "write_normal_map",
]
