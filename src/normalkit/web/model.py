"""A user's model as the studio's 3D view draws it with its own materials.

The mesh is the one the view always had (every primitive in world space, merged, centred and scaled to radius 1:
:func:`normalkit.web.routes.meshes.view_payload`); beside it, ``parts`` (each primitive's range of the index
buffer and its material), ``materials`` (glTF's factors and which image each texture slot reads) and
``images`` (the file's own bytes where the browser decodes them, PNG or JPEG; other images decoded here and
sent as PNG). What the view does not draw is said in ``notes``: a texture on UV set 1 or with
KHR_texture_transform is drawn on set 0 untransformed, BLEND as opaque.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

BROWSER_IMAGES = ("image/png", "image/jpeg")

#: the texture slots the view binds, by the name the page uses and the Material field
SLOTS = {"base": "base_color_texture", "normal": "normal_texture", "metallic_roughness": "metallic_roughness_texture",
         "occlusion": "occlusion_texture", "emissive": "emissive_texture"}


def model_payload(path: Path, name: str) -> dict[str, Any]:
    """The view's payload of the model at ``path`` (``name``: what the page calls it), with its materials."""
    from ..io import load_scene
    from ..mesh import merge
    from ..ops.meshes import scene_parts
    from .routes.meshes import view_payload

    scene = load_scene(path)
    meshes, _, _ = scene_parts(path, "model", scene=scene)
    merged = meshes[0] if len(meshes) == 1 else merge(meshes, name=Path(name).stem)
    payload = view_payload(merged, name)
    count = len(scene.materials)
    parts, first = [], 0
    for m in meshes:
        k = m.material if m.material is not None and 0 <= m.material < count else None
        parts.append({"first": first, "count": 3 * len(m.faces), "material": k})
        first += 3 * len(m.faces)
    notes: set[str] = set()
    used: set[int] = set()
    materials = [_material(mt, len(scene.images), used, notes) for mt in scene.materials]
    images = [_image(im) if i in used else None for i, im in enumerate(scene.images)]
    return {**payload, "parts": parts, "materials": materials, "images": images, "notes": sorted(notes)}


def _material(mt: Any, n_images: int, used: set[int], notes: set[str]) -> dict[str, Any]:
    textures: dict[str, int | None] = {}
    for key, field in SLOTS.items():
        ref = getattr(mt, field)
        if ref is None or not 0 <= ref.image < n_images:
            textures[key] = None
            continue
        if ref.texcoord != 0:
            notes.add("a texture on UV set 1 is drawn on set 0")
        if ref.offset != (0.0, 0.0) or ref.rotation != 0.0 or ref.uv_scale != (1.0, 1.0):
            notes.add("KHR_texture_transform is not drawn in the 3D view (normalkit render draws it)")
        used.add(ref.image)
        textures[key] = ref.image
    if mt.alpha_mode == "BLEND":
        notes.add("BLEND materials are drawn opaque")
    return {"name": mt.name, "base_color": [float(c) for c in mt.base_color], "metallic": float(mt.metallic),
            "roughness": float(mt.roughness),
            "normal_scale": float(mt.normal_texture.scale) if mt.normal_texture is not None else 1.0,
            "occlusion_strength": float(mt.occlusion_texture.scale) if mt.occlusion_texture is not None else 1.0,
            "emissive": [float(c) * float(mt.emissive_strength) for c in mt.emissive],
            "alpha_mode": mt.alpha_mode, "alpha_cutoff": float(mt.alpha_cutoff), "double_sided": bool(mt.double_sided),
            "textures": textures}


def _image(im: Any) -> dict[str, str]:
    """An image as the browser can decode it: the stored bytes, or a PNG of its pixels."""
    if im.data and im.mime_type in BROWSER_IMAGES:
        return {"mime": im.mime_type, "data": base64.b64encode(im.data).decode("ascii")}
    import numpy as np

    from ..io import decode_image_bytes
    from ..io.png import encode_png

    pixels = im.pixels if im.pixels is not None else decode_image_bytes(im.data, what=im.name or "texture")
    a = np.asarray(pixels)
    if a.dtype != np.uint8:  # 16-bit or float texels: 8 bits are what the view samples
        a = np.round(np.clip(a / 65535.0 if a.dtype == np.uint16 else a, 0, 1) * 255).astype(np.uint8)
    return {"mime": "image/png", "data": base64.b64encode(encode_png(a, compression=1)).decode("ascii")}
