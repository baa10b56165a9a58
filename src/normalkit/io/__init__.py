"""Image and normal-map files: the only package in normalkit that opens files."""

from .images import (
    FLOAT_SUFFIXES,
    READ_SUFFIXES,
    WRITE_SUFFIXES,
    Image,
    convention_meta,
    read_image,
    read_normal_map,
    write_image,
    write_normal_map,
)

__all__ = [
    "FLOAT_SUFFIXES", "READ_SUFFIXES", "WRITE_SUFFIXES", "Image", "convention_meta", "read_image",
    "read_normal_map", "write_image", "write_normal_map",
]
