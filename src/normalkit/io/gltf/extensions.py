"""The extensions normalkit reads and writes: KHR_lights_punctual (lights placed by their nodes),
KHR_texture_transform (a texture reference's offset, rotation and scale), KHR_materials_emissive_strength; and
the list of those a file uses that normalkit does not draw."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ...errors import NormalkitError
from ...scene import Light, Scene, TextureRef
from .check import optional
from .constants import SUPPORTED_EXTENSIONS, SUPPORTED_MATERIAL_EXTENSIONS

__all__ = ["SUPPORTED_EXTENSIONS", "SUPPORTED_MATERIAL_EXTENSIONS", "light_def", "light_matrix", "read_light",
           "read_texture_transform", "texture_transform_def", "transformed", "unsupported_features"]




def read_texture_transform(ref: TextureRef, info) -> TextureRef:
    """``ref`` with the KHR_texture_transform of its textureInfo (checked by ``check_document``)."""
    ext = (info.extensions or {}).get("KHR_texture_transform")
    if ext:
        ref.offset = tuple(float(v) for v in optional(ext, "offset", (0.0, 0.0)))  # type: ignore[assignment]
        ref.rotation = float(optional(ext, "rotation", 0.0))
        ref.uv_scale = tuple(float(v) for v in optional(ext, "scale", (1.0, 1.0)))  # type: ignore[assignment]
    return ref


def transformed(ref: TextureRef) -> bool:
    return ref.offset != (0.0, 0.0) or ref.rotation != 0.0 or tuple(ref.uv_scale) != (1.0, 1.0)


def texture_transform_def(ref: TextureRef) -> dict:
    return {"KHR_texture_transform": {"offset": list(ref.offset), "rotation": ref.rotation,
                                      "scale": list(ref.uv_scale)}}


def unsupported_features(scene: Scene) -> dict[str, list[str]]:
    """Extensions a glTF scene uses that normalkit does not draw: {extension: [where, ...]} (the materials'
    own lists, ``Material.unsupported``, then the document's other ``extensionsUsed``)."""
    found: dict[str, list[str]] = {}
    for i, m in enumerate(scene.materials):
        for k in m.unsupported:
            found.setdefault(k, []).append(f"material {i} {m.name!r}" if m.name else f"material {i}")
    used = scene.document.extensionsUsed if scene.document is not None else None
    for k in used or []:
        if k not in SUPPORTED_EXTENSIONS and k not in found:
            found[k] = ["the document"]
    return found


def read_light(doc, index: int, world: NDArray, path: Path) -> Light:
    """KHR_lights_punctual light ``index`` (checked by ``check_document``), placed by its node's world matrix:
    it shines down the node's -Z."""
    d = doc.extensions["KHR_lights_punctual"]["lights"][index]
    axis = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise NormalkitError(f"{path}: KHR_lights_punctual light {index}: its node is scaled to nothing")
    axis /= norm
    spot = d.get("spot") or {}
    try:
        return Light(kind=d["type"], vector=tuple(-axis) if d["type"] == "directional" else tuple(world[:3, 3]),
                     color=tuple(float(v) for v in optional(d, "color", (1.0, 1.0, 1.0))),  # type: ignore[arg-type]
                     intensity=float(optional(d, "intensity", 1.0)), direction=tuple(axis),
                     range=d.get("range"), inner_cone=float(optional(spot, "innerConeAngle", 0.0)),
                     outer_cone=float(optional(spot, "outerConeAngle", np.pi / 4)), name=str(optional(d, "name", "")))
    except NormalkitError as exc:  # a world matrix that makes the light non-finite
        raise NormalkitError(f"{path}: KHR_lights_punctual light {index}: {exc}") from None


def light_def(lt: Light) -> dict:
    d: dict = {"type": lt.kind, "color": list(lt.color), "intensity": lt.intensity}
    if lt.name:
        d["name"] = lt.name
    if lt.range is not None and lt.kind != "directional":
        d["range"] = lt.range
    if lt.kind == "spot":
        d["spot"] = {"innerConeAngle": lt.inner_cone, "outerConeAngle": lt.outer_cone}
    return d


def light_matrix(lt: Light) -> list[float]:
    """A node matrix whose -Z is the light's direction, at the light's position (column-major)."""
    axis = -np.asarray(lt.vector, float) if lt.kind == "directional" else np.asarray(lt.direction, float)
    z = -axis / np.linalg.norm(axis)
    up = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    if lt.kind != "directional":
        m[:3, 3] = lt.vector
    return m.T.reshape(-1).tolist()
