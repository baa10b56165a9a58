"""Baking high-poly detail into low-poly normal maps (Embree ray casting; the renderer's frame rule inverted).

Its names are imported when first used, so that :mod:`normalkit.bake.kinds` (the table of maps the command
line's options read) comes without numba and Embree."""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {"SPACES": "core", "BakeReport": "core", "BakeResult": "core", "MapSettings": "core",
          "bake_normals": "core", "merge_high": "core", "rasterize_uv": "raster", "VerifyReport": "verify",
          "bilinear": "verify", "verify_bake": "verify"}

__all__ = ["SPACES", "BakeReport", "BakeResult", "MapSettings", "VerifyReport", "bake_normals", "bilinear",
           "merge_high", "rasterize_uv", "verify_bake"]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module 'normalkit.bake' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
